# Regression: ValueError: a date that does not exist
summary: 2024-02-30
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
