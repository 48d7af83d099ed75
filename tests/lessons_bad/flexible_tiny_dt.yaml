# Regression: OverflowError in Ts / dt
title: t
experiment:
  system: flexible_link
  controllers:
    pd: {kind: pd}
  Ts: 0.002
  dt: 1.0e-300
