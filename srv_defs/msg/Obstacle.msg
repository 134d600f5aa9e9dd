# One static obstacle of the cell: one shape, as one entry of MoveIt's moveit_msgs/CollisionObject.
# Units: m. Conventions: docs/collision.md of loadopt_ros.

# Unique name; it is what the distance report names ("yumi_link_6_r" - "table").
string id

# Frame of `pose`: empty = the model's base frame, otherwise any link or frame of the model.
string frame_id

# The shape. primitive.type BOX (dimensions: x, y, z full side lengths), SPHERE (radius) or
# CYLINDER (height, radius as shape_msgs orders them; axis along the pose's z). CONE and PRISM are
# rejected. Leave primitive.type 0 for a plane (next field).
shape_msgs/SolidPrimitive primitive

# Used only with primitive.type 0: the plane a x + b y + c z + d = 0 in the pose's axes (coef
# a b c d, (a, b, c) not zero). The solid is the half-space a x + b y + c z + d <= 0: for a table
# top at the pose's origin, coef = [0, 0, 1, 0] (solid below z = 0).
shape_msgs/Plane plane

# Placement of the shape in frame_id (an all-zero quaternion is taken as the identity).
geometry_msgs/Pose pose

# Links allowed to touch this obstacle (no distance is checked between them and it): a tool that
# presses on a workpiece touches it by design. Every name must be a link of the model.
string[] touch_links
