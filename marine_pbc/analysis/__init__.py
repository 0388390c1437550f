"""Metrics of a run and the comparison of controllers (library half of ``marine-pbc compare``).
"""
