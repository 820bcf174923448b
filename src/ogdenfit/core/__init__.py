"""Shared base of the package: argument checks, number formatting, atomic writes, warnings.

Nothing here knows about rubber or chains; every other subpackage may use it.
"""
