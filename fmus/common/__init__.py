"""Pieces shared by every unit: variable declarations, validation, implicit stepping, FMI harness."""
