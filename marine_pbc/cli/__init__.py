"""The ``marine-pbc`` command line: every command, exit codes, signals, progress.
"""
