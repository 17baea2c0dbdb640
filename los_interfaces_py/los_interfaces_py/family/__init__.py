"""Scenario families: generated scenario files that nobody tuned (``los_scenario generate``).

``generate(family, seed, index)`` draws file ``index`` of a family (``FAMILIES``: ``smooth``,
``sharp``, ``stops``, ``mixed``) from ``numpy.random.default_rng([seed, index])``: the same
(family, seed, index) gives the same bytes, and ``count`` files are files 0 .. count - 1, so
a shorter family is a prefix of a longer one. Every file loads with ``scenario.load`` and has no
``estimation`` section. What is drawn, in which ranges: ``ranges`` (``markdown_table()``, the
table of docs/usage.md). Pure: numpy and PyYAML, no rclpy.
"""

from los_interfaces_py.family.generator import (
    FAMILIES,
    MOTION_FAMILIES,
    FamilyError,
    GeneratedScenario,
    file_stem,
    generate,
    generate_family,
)
from los_interfaces_py.family.ranges import markdown_table

__all__ = [
    "FAMILIES",
    "MOTION_FAMILIES",
    "FamilyError",
    "GeneratedScenario",
    "file_stem",
    "generate",
    "generate_family",
    "markdown_table",
]
