"""Bundled MJCF models, installed as ``marine_pbc.models``.

A package only so that the wheel and the editable install both find these files
through :mod:`marine_pbc.resources`; it holds no code.
"""
