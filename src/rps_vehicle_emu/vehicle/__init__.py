"""The vehicle core: longitudinal flight model, three-loop CAS, uncertainties, trim, stepping.

Pure: no I/O, no clock, no global random state. Time and random generators are arguments.
"""
