# Regression: a select option that is not a number
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
controls:
  - id: model
    label: Model
    path: friction.model
    widget: select
    options:
      - {value: coulomb, label: Coulomb}
      - {value: .nan, label: NaN}
