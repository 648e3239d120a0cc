"""nibble: tire-nonuniformity steering-nibble co-simulation (build, run, study)."""

__version__ = "0.1.0"
