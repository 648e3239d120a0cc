"""The three units of the front-corner nibble model, each packaged as an FMI 2.0 CS FMU.

Each unit folder holds the plain equations (``equations.py``, no FMI), its parameter table and
the thin pythonfmu adapter (``slave.py``). ``fmus.common`` holds what all three share.
"""
