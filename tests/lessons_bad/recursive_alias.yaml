loop: &loop [1, *loop]
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
