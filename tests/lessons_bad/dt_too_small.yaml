# Regression: dt below what a live class can run
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
  dt: 1.0e-6
