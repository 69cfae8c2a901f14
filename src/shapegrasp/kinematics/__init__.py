"""Kinematics of the real hands: where their fingers move, one module a hand.

A hand's *selection model* (:mod:`shapegrasp.hands`) decides which
configuration to use; its *kinematics* (here) say where that configuration
puts the fingers. The simulation and the drivers use the kinematics only.
"""
