"""The robot in a physics simulator: MuJoCo as the robot, joint torques measured, not predicted.

Conventions (written once here; docs/sim.md refers to this docstring):

- The simulated robot is MuJoCo's own model of the project's URDF (``mjmodel.build``): MuJoCo's
  URDF importer reads the bodies, inertias, joint axes and limits; collision meshes are the
  files ``collision.mesh_paths`` finds (the one mesh lookup), visuals are dropped. Gravity is
  -9.81 m/s^2 along the world z, as in ``model.GRAVITY``. Nothing of pinocchio's model enters
  the simulation: the project's model only *predicts* (``statics.joint_loads``), MuJoCo
  *measures* (``data.actuator_force``, ``qfrc_actuator``, ``qfrc_constraint``).
- Contact: only the tool tip touches the world. A sphere of ``SimSettings.tip_radius`` (m)
  centred on the TCP, massless, in a massless body welded to the TCP frame, is the only robot
  geometry with contacts; the surface is a box whose face is the plane through the task's TCP
  position normal to the task force (the face at the tip sphere's surface). The contact is
  frictionless by default (``condim`` 1): the surface pushes back along its normal only, so the
  wrench on the tool is the pure force of the task, about the TCP.
- F/T sensor: MuJoCo ``force`` and ``torque`` sensors on a site at the TCP in the tip body,
  i.e. between the tool and its tip: they read the contact wrench alone, as a tared flange
  sensor with the tool's weight compensated would (the tool's mass is the robot's, in G).
  ``ft_wrench`` turns the reading into the task's convention (statics.py): the wrench the tool
  exerts on its environment, base axes, about the TCP.
- Joint servos (``servo.py``): one MuJoCo ``position`` actuator per joint (implicit damping),
  gains from the joint's own inertia at the start posture, with the feed-forward of MuJoCo's
  gravity and Coriolis forces, of the measured contact load and of the reference's velocity (so
  the steady-state position error is 0 under load); force range = the joint's effort limit (the
  actuator saturates there).
- Force loop (``force_loop.py``): admittance along the pressing axis n = F / |F|: the TCP
  reference moves along n at a speed proportional to the force error; the joint reference
  follows it through MuJoCo's own TCP Jacobian (damped least squares, orientation held).

Modules: ``settings`` (SimSettings), ``mjmodel`` (the MuJoCo model), ``servo``, ``force_loop``,
``scenarios`` (the press tasks of each robot), ``runs`` (the runs a / b and their figures),
``path_run`` (a timed path executed while pressing), ``report`` (tables, JSON, plots), ``live``
(the simulation stepped by a process: ``loadopt_ros/ros/sim_robot.py``).
"""

from .settings import SimSettings

__all__ = ["SimSettings"]
