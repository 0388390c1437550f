"""What runs write and read: rerun recordings, CSV, output-file safety, signals held during
renames.
"""
