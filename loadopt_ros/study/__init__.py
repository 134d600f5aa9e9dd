"""Studies: thousands of solves over sweeps of one base task, run on Ray (docs/studies.md).

    from loadopt_ros.study import load_study, run_study, RunSettings
    study = load_study("examples/yumi_plate_study.yaml")
    report = run_study(study, "out.parquet", RunSettings(workers=2))

Modules: ``spec`` (the study file, task enumeration), ``sweeps`` (positions, orientations,
wrenches, placements, tools, masks, objectives), ``geometry`` (base placements), ``solving`` (one
task -> one row), ``runner`` (Ray actors, streaming, resume), ``journal`` (incremental output),
``table`` (the Parquet columns), ``summary``, ``plot``, ``cli`` (``loadopt study``). Nothing here
is imported by the node; ray and pyarrow are imported only inside the functions that use them.
"""

from .errors import StudyError
from .runner import RunReport, RunSettings, run_study
from .spec import Study, StudyTask, TaskSpec, load_study, study_from_dict

__all__ = [
    "StudyError",
    "RunReport",
    "RunSettings",
    "run_study",
    "Study",
    "StudyTask",
    "TaskSpec",
    "load_study",
    "study_from_dict",
]
