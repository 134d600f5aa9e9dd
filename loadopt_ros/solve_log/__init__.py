"""The solve log: every answered ComputeBestConfiguration call in an MCAP file (rosbag2 profile).

One file per node run under ``log_dir`` (default ``$ROS_LOG_DIR/loadopt``, else
``$ROS_HOME/log/loadopt``, else ``~/.ros/log/loadopt``), named by the start time
(``loadopt_YYYY_MM_DD-HH_MM_SS_<n>.mcap``, ``n`` counting the size rotations). docs/logging.md
describes the records; in short, profile ``ros2``, ``ros2msg`` schemas with the complete
definitions in rosbag2's layout (``MSG:`` headers named as the fields spell the types), CDR
messages.

Channels (one per record kind):

- ``<node>/solve_log/model``: ``loadopt_interfaces/msg/ModelRecord`` (URDF and parameters, once
  per model and file);
- ``<service>/_service_event``: ``loadopt_interfaces/srv/ComputeBestConfiguration_Event``
  (REQUEST_RECEIVED with the request, RESPONSE_SENT with the response: what rosbag2 records for
  a service);
- ``<node>/solve_log/solve``: ``loadopt_interfaces/msg/SolveRecord`` (start, its source, the task
  as a task file, statistics);
- ``<node>/compute_best_path/goal`` and ``.../result``:
  ``loadopt_interfaces/action/ComputeBestPath_Goal`` / ``_Result``, and ``<node>/solve_log/path``:
  ``loadopt_interfaces/msg/PathRecord`` (goal id, start, the path task as a path file,
  statistics): one ComputeBestPath goal (``path_log``).

Durability: the records of one solve go into one MCAP chunk, followed by a provisional end of
file (DataEnd, a Footer without summary, the closing magic); chunk and end are written with one
``os.pwrite`` and ``os.fsync``-ed before ``log_solve`` returns. The next solve overwrites the
provisional end. A killed process therefore leaves a valid MCAP file (no summary: readers scan it)
that holds every solve ``log_solve`` had returned for. ``close()`` writes the full summary.

Failures never raise to the caller: an OS error (folder not writable, disk full) switches the log
off; ``ok`` turns false and ``message`` says why. A failed write first cuts the file back to its
last complete solve and rewrites that solve's provisional end, so every reader still opens it.
File names are created with O_EXCL (never shared); ``max_total_bytes`` caps the folder (oldest
files first, never the current one); ``max_record_bytes`` bounds what one solve puts into the
log (a larger one is logged summarised, flagged in ``stats.log_truncated``).

Neither the writer nor the reader imports ROS: the writer encodes CDR (rosbags) from the complete
definitions it builds from the installed .msg/.srv files (``AMENT_PREFIX_PATH``; it takes rclpy
message objects or dicts), the reader (``read_solve_log``) decodes with the schemas stored in the
file. docs/logging.md has the details.

Modules: ``definitions`` (type names, complete definitions), ``encoding`` (plain values, text
fields, CDR encoders and decoders), ``writer`` (``SolveLog``), ``files`` (the committing stream,
file names, the folder's size cap), ``solve_record`` (one solve's records, encoded and bounded),
``reader`` (``read_solve_log``),
``replay`` (``loadopt replay`` / ``loadopt export``), ``path_log`` (the path action's records),
``path_replay`` (logged paths re-solved and exported).
"""

from .definitions import (
    DEFAULT_MAX_FILE_BYTES,
    DEFAULT_MAX_RECORD_BYTES,
    DEFAULT_NODE_NAME,
    DEFAULT_SERVICE,
    INTERFACE_PACKAGE,
    MODEL_RECORD_TYPE,
    PATH_GOAL_TYPE,
    PATH_RECORD_TYPE,
    PATH_RESULT_TYPE,
    REQUEST_RECEIVED,
    RESPONSE_SENT,
    SERVICE_EVENT_TYPE,
    SERVICE_TYPE,
    SOLVE_RECORD_TYPE,
    complete_definition,
)
from .encoding import load_text, message_to_dict, plain
from .reader import (
    LoggedModel,
    LoggedPath,
    LoggedSolve,
    SolveLogContents,
    log_files,
    read_solve_log,
)
from .files import default_log_dir
from .writer import SolveLog

__all__ = [
    "SolveLog",
    "default_log_dir",
    "read_solve_log",
    "log_files",
    "LoggedModel",
    "LoggedSolve",
    "LoggedPath",
    "SolveLogContents",
    "complete_definition",
    "load_text",
    "message_to_dict",
    "plain",
    "INTERFACE_PACKAGE",
    "SERVICE_TYPE",
    "MODEL_RECORD_TYPE",
    "SOLVE_RECORD_TYPE",
    "PATH_GOAL_TYPE",
    "PATH_RESULT_TYPE",
    "PATH_RECORD_TYPE",
    "SERVICE_EVENT_TYPE",
    "REQUEST_RECEIVED",
    "RESPONSE_SENT",
    "DEFAULT_MAX_FILE_BYTES",
    "DEFAULT_MAX_RECORD_BYTES",
    "DEFAULT_NODE_NAME",
    "DEFAULT_SERVICE",
]
