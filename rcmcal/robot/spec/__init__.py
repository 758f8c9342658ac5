"""YAML robot specs: declare a robot without Python, beside its URDF.

A robot spec has the fields of :class:`~rcmcal.robot.spec.RobotSpec`, in the units people
use (millimetres and degrees)::

    format_version: 1            # optional; the only version so far
    name: myarm                  # required: the name shown in messages and reports
    description: my lab's arm    # optional
    urdf: myarm.urdf             # required: path relative to this YAML file (or absolute)
    tip_frame: needle_tip        # required: a frame (link) of the URDF at the needle tip
    needle_axis: z               # optional (default z): x, -y, ... or [ax, ay, az], tip frame
    home:                        # optional: joint -> value; DEGREES for revolute and
      joint_2: 20                #   continuous joints, MILLIMETRES for prismatic ones;
      joint_3: 100               #   missing joints are 0; without home: a bare URDF's derived one
    aliases:                     # optional: short name -> <joint>.<component>
      d6: holder.x
    instrument_parameters: [d6, holder.y]   # optional: aliases or parameter names
    planes:                      # optional: exactly two working planes, world normals
      - {name: xz, normal: [0, 1, 0]}
      - {name: yz, normal: [1, 0, 0]}
    needle_length_mm: 35         # optional (default 35)
    rcm_distance_mm: 20          # optional (default 20)
    arm_accuracy:                # optional: the arm's accuracy class (half-widths)
      joint_offset_deg: 0.05     #   default 0.05 deg per joint zero offset
      link_length_mm: 0.1        #   default 0.1 mm per link length

:func:`load_robot_spec` checks the YAML's shape (unknown keys, types, units) and then the
spec against its URDF with :func:`spec_problems`, raising :class:`RobotSpecError` naming the
file, the key and the fix. :func:`spec_problems` is the one robot-spec validation: the YAML
loader, :func:`rcmcal.robot.resolve.resolve_robot` (through :func:`check_spec`) and
:func:`rcmcal.testing.check_robot_spec` all use it, so a robot declared in YAML, by a plugin or
by a test meets the same rules. :func:`dump_robot_spec` writes a spec back (SI in, mm and
degrees out).

The package: :mod:`.declaration` (the spec, its keys and defaults), :mod:`.validation` (the
one validation), :mod:`.yaml_file` (the YAML edge); everything is imported from here.
"""

from rcmcal.robot.spec.declaration import (
    DEFAULT_JOINT_OFFSET_DEG,
    DEFAULT_LINK_LENGTH_MM,
    DEFAULT_NEEDLE_LENGTH_MM,
    DEFAULT_RCM_DISTANCE_MM,
    FORMAT_VERSION,
    KNOWN_KEYS,
    MAX_NEEDLE_LENGTH_M,
    MIN_MOVABLE_JOINTS,
    OPTIONAL_KEYS,
    REQUIRED_KEYS,
    SPEC_FILE_BYTES,
    ArmAccuracy,
    RobotSpec,
    RobotSpecError,
)
from rcmcal.robot.spec.validation import SpecProblem, check_spec, spec_problems
from rcmcal.robot.spec.yaml_file import (
    dump_robot_spec,
    load_robot_spec,
    load_robot_spec_and_model,
    robot_spec_from_dict,
    robot_spec_to_dict,
)

__all__ = [
    "DEFAULT_JOINT_OFFSET_DEG",
    "DEFAULT_LINK_LENGTH_MM",
    "ArmAccuracy",
    "DEFAULT_NEEDLE_LENGTH_MM",
    "DEFAULT_RCM_DISTANCE_MM",
    "FORMAT_VERSION",
    "KNOWN_KEYS",
    "MAX_NEEDLE_LENGTH_M",
    "MIN_MOVABLE_JOINTS",
    "OPTIONAL_KEYS",
    "REQUIRED_KEYS",
    "SPEC_FILE_BYTES",
    "RobotSpec",
    "RobotSpecError",
    "SpecProblem",
    "check_spec",
    "dump_robot_spec",
    "load_robot_spec",
    "load_robot_spec_and_model",
    "robot_spec_from_dict",
    "robot_spec_to_dict",
    "spec_problems",
]
