# Regression: an infinite control bound
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
controls:
  - id: ki
    label: Ki
    path: controller.Kv
    widget: slider
    min: 0
    max: .inf
