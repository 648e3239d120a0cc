"""How the units pack themselves into FMUs: the pythonfmu build (:mod:`.pythonfmu_fmu`, the
reference) and the native C build (:mod:`.native_fmu`), each one unit into one FMU file.

Like the rest of ``fmus/`` it imports nothing outside ``fmus/``: the caller (``nibble build``)
chooses the folders, makes each write atomic and passes the parser of unit strings that the
modelDescription's ``UnitDefinitions`` need.
"""
