# Regression: a Latin-1 file was reported at line 0
summary: café noir
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
