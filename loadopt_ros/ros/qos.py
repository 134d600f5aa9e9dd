"""The QoS profiles of the node's topic subscriptions, each written once.

- ``sensor()``: BEST_EFFORT, VOLATILE, keep the last 10: streams a publisher sends with the
  sensor-data profile (``joint_states``, a Follow goal's ``target_pose`` and ``wrench``). A
  best-effort subscription also matches a RELIABLE publisher, so it takes both.
- ``latched()``: RELIABLE, TRANSIENT_LOCAL, keep the last 1: a description published once
  (``robot_description``, as robot_state_publisher offers it), which a late subscriber still gets;
  the node's own answers (``~/best_configuration``, the ghost markers) go out the same way.
- ``service(depth)``: RELIABLE, VOLATILE, keep the last ``depth`` requests (the parameter
  ``service_queue_depth``).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def sensor() -> QoSProfile:
    """Returns the profile of sensor-data streams (a new object each call)."""
    return QoSProfile(
        depth=10,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def latched() -> QoSProfile:
    """Returns the profile of a latched description topic (a new object each call)."""
    return QoSProfile(
        depth=1,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def service(depth: int) -> QoSProfile:
    """Returns the profile of the node's service: ``depth`` requests held (reliable)."""
    return QoSProfile(
        depth=int(depth),
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
