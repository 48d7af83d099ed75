"""Numerics of the Adaptive Control Lab: plants, friction, approximators, controllers,
references and the fixed-step closed loop. No web, no files, no globals."""
