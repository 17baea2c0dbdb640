"""Shared contract of the LOS tracking packages.

Pure Python (numpy, PyYAML): the scenario files and their loader, and the range-bearing
measurement convention that sensors produce and the observer's filters invert.
"""
