"""Bundled scenario files, installed as ``marine_pbc.scenarios``.

A package only so that the wheel and the editable install both find these files
through :mod:`marine_pbc.resources`; it holds no code.
"""
