"""Reference trajectories η*(t) and their derivatives (pure numpy).
"""
