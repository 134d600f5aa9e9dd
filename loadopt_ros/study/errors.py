"""The one error a study file raises: ``StudyError`` (an ``InvalidTask``), naming the bad key."""

from ..exceptions import InvalidTask


class StudyError(InvalidTask):
    """A study file (or its sweeps, or its base task) has a bad key or value; the message names
    the key path, e.g. ``sweep.positions.plane.nu``."""
