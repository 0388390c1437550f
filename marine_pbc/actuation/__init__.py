"""Thrusters (curves, dead band, rate limits), thrust allocation and thruster faults (pure
numpy; no MuJoCo).
"""
