# Regression: an empty range
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
controls:
  - {id: ki, label: Ki, path: controller.Kv, widget: number, min: 2, max: 2}
