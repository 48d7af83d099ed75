"""Closed loops: a plant, its controller and its reference compiled into one stepping
kernel, each exposed as a ``sim.simulate.Simulation``."""
