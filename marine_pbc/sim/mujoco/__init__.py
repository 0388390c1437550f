"""MuJoCo models, the clean (numpy) simulator and the process-global callbacks.
"""
