"""URDF text for the quadrotor and the 12-DOF biped, generated from robots.py.

Nothing here holds a number of its own that matters to the dynamics: masses,
lengths, limits and efforts all come from :class:`QuadrotorParams` and
:class:`BipedParams`. Inertias are those of the simple solids drawn for each
link (box or cylinder of the link's mass), which gives the orders of
magnitude of the reference model (torso ~1e-2 kg m^2, leg links 1e-4..1e-3).

Biped layout (every joint frame parallel to the pelvis frame at q = 0):

* ``pelvis`` is the base link. Its inertial origin is its link frame, so
  pybullet's base pose is the URDF pelvis frame. It carries only
  :data:`PELVIS_MASS` (pybullet needs a non-zero base mass); the torso mass
  sits in ``torso``, rigidly fixed ``torso_com_height`` above the pelvis, so
  the whole-body CoM is what robots.py describes.
* per leg, ``<s>_hip_yaw_link`` (0.243 kg), ``<s>_hip_roll_link`` (1.045 kg),
  ``<s>_thigh`` (3.095 kg), ``<s>_shank`` (2.401 kg),
  ``<s>_ankle_pitch_link`` (1.045 kg), ``<s>_foot`` (0.223 kg), one child of
  each joint in :data:`BIPED_JOINT_NAMES` order. The hip yaw, roll and pitch
  joints all sit at the hip centre (0, +-hip_width/2, -hip_drop); the knee
  ``thigh`` below; ankle pitch and roll at the ankle ``shank`` below the
  knee. The hip-yaw, hip-roll and ankle-pitch links are short connectors
  whose mass is placed at their joint centre; thigh and shank have their CoM
  at mid length; the foot's CoM is the centre of its sole box.
* the foot is a flat box ``foot_length`` x ``foot_width`` x
  ``foot_thickness`` whose bottom face (the sole) is ``ankle_to_sole`` below
  the ankle, centred ``foot_x_offset`` ahead of it. The feet and the torso
  have collision boxes; thigh and shank carry slim cylinders (for falls)
  that stay clear of the ground while standing.
* pybullet joint (and child link) index i is ``BIPED_JOINT_NAMES[i]`` for
  i < 12; the fixed torso joint comes last, so the torso is link 12.

Quadrotor: one rigid ``base_link`` whose frame is its CoM, principal axes
aligned with the body frame (x forward, z along the thrust), X-configured
arms of ``arm_length`` for the drawing, and a collision box whose bottom
sits :data:`QUAD_LANDING_HEIGHT` below the CoM.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from .robots import LEG_JOINT_AXES, LEG_JOINTS, BipedParams, QuadrotorParams

#: Mass of the pelvis base link (kg): small, but non-zero so pybullet treats
#: the base as dynamic. It is on top of BipedParams.total_mass.
PELVIS_MASS = 0.01
#: Distance from the quadrotor CoM down to the bottom of its collision box (m).
QUAD_LANDING_HEIGHT = 0.05

_THIGH_RADIUS = 0.03
_SHANK_RADIUS = 0.025
_CONNECTOR_SIZE = 0.04


def _v(values) -> str:
    return " ".join(f"{float(x):.6g}" for x in values)


def _box_inertia(mass: float, size) -> tuple[float, float, float]:
    x, y, z = size
    return (mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0, mass * (x * x + y * y) / 12.0)


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """Solid cylinder along z."""
    side = mass * (3.0 * radius * radius + length * length) / 12.0
    return (side, side, 0.5 * mass * radius * radius)


def _inertial(mass: float, inertia, origin=(0.0, 0.0, 0.0)) -> str:
    ixx, iyy, izz = inertia
    return (
        f'    <inertial>\n      <origin xyz="{_v(origin)}" rpy="0 0 0"/>\n      <mass value="{mass:.6g}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n    </inertial>\n'
    )


def _shape(tag: str, geometry: str, origin=(0.0, 0.0, 0.0), material: str = "") -> str:
    mat = f'      <material name="{material}"/>\n' if material and tag == "visual" else ""
    return (
        f'    <{tag}>\n      <origin xyz="{_v(origin)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geometry}</geometry>\n{mat}    </{tag}>\n"
    )


def _box(size) -> str:
    return f'<box size="{_v(size)}"/>'


def _cylinder(radius: float, length: float) -> str:
    return f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>'


_MATERIALS = (
    '  <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material>\n'
    '  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>\n'
    '  <material name="dark"><color rgba="0.15 0.15 0.18 1"/></material>\n'
)


# ------------------------------------------------------------------- biped


def _leg_links(p: BipedParams, side: str) -> str:
    """Links of one leg, in LEG_JOINTS order (child of each joint)."""
    m_yaw, m_roll, m_thigh, m_shank, m_apitch, m_foot = p.leg_masses
    cube = (_CONNECTOR_SIZE,) * 3
    foot_size = (p.foot_length, p.foot_width, p.foot_thickness)
    foot_centre = (p.foot_x_offset, 0.0, -p.ankle_to_sole + 0.5 * p.foot_thickness)
    thigh_mid = (0.0, 0.0, -0.5 * p.thigh)
    shank_mid = (0.0, 0.0, -0.5 * p.shank)
    links = [
        (
            f"{side}_hip_yaw_link",
            _inertial(m_yaw, _box_inertia(m_yaw, cube)) + _shape("visual", _box(cube), material="dark"),
        ),
        (
            f"{side}_hip_roll_link",
            _inertial(m_roll, _box_inertia(m_roll, cube)) + _shape("visual", _box(cube), material="dark"),
        ),
        (
            f"{side}_thigh",
            _inertial(m_thigh, _cylinder_inertia(m_thigh, _THIGH_RADIUS, p.thigh), thigh_mid)
            + _shape("visual", _cylinder(_THIGH_RADIUS, p.thigh), thigh_mid, "grey")
            + _shape("collision", _cylinder(_THIGH_RADIUS, 0.6 * p.thigh), thigh_mid),
        ),
        (
            f"{side}_shank",
            _inertial(m_shank, _cylinder_inertia(m_shank, _SHANK_RADIUS, p.shank), shank_mid)
            + _shape("visual", _cylinder(_SHANK_RADIUS, p.shank), shank_mid, "grey")
            + _shape("collision", _cylinder(_SHANK_RADIUS, 0.6 * p.shank), shank_mid),
        ),
        (
            f"{side}_ankle_pitch_link",
            _inertial(m_apitch, _box_inertia(m_apitch, cube)) + _shape("visual", _box(cube), material="dark"),
        ),
        (
            f"{side}_foot",
            _inertial(m_foot, _box_inertia(m_foot, foot_size), foot_centre)
            + _shape("visual", _box(foot_size), foot_centre, "orange")
            + _shape("collision", _box(foot_size), foot_centre),
        ),
    ]
    out = []
    for name, body in links:
        contact = ""
        if name.endswith("_foot"):
            contact = (
                f'    <contact>\n      <lateral_friction value="{p.foot_friction:.6g}"/>\n'
                '      <spinning_friction value="0.01"/>\n      <rolling_friction value="0.0"/>\n    </contact>\n'
            )
        out.append(f'  <link name="{name}">\n{contact}{body}  </link>\n')
    return "".join(out)


def _leg_joints(p: BipedParams, side: str, sign: float) -> str:
    """Joints of one leg: hip yaw/roll/pitch at the hip centre, knee, ankle pitch/roll."""
    names = [f"{side}_{j}" for j in LEG_JOINTS]
    parents = ["pelvis"] + [
        f"{side}_hip_yaw_link",
        f"{side}_hip_roll_link",
        f"{side}_thigh",
        f"{side}_shank",
        f"{side}_ankle_pitch_link",
    ]
    children = [
        f"{side}_hip_yaw_link",
        f"{side}_hip_roll_link",
        f"{side}_thigh",
        f"{side}_shank",
        f"{side}_ankle_pitch_link",
        f"{side}_foot",
    ]
    origins = [
        (0.0, sign * 0.5 * p.hip_width, -p.hip_drop),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, -p.thigh),
        (0.0, 0.0, -p.shank),
        (0.0, 0.0, 0.0),
    ]
    out = []
    for i, name in enumerate(names):
        out.append(
            f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parents[i]}"/>\n    <child link="{children[i]}"/>\n'
            f'    <origin xyz="{_v(origins[i])}" rpy="0 0 0"/>\n    <axis xyz="{_v(LEG_JOINT_AXES[i])}"/>\n'
            f'    <limit lower="{p.joint_lower[i]:.6g}" upper="{p.joint_upper[i]:.6g}" '
            f'effort="{p.joint_effort[i]:.6g}" velocity="{p.joint_velocity:.6g}"/>\n'
            f'    <dynamics damping="{p.joint_damping:.6g}" friction="0"/>\n  </joint>\n'
        )
    return "".join(out)


def biped_urdf(params: BipedParams = BipedParams()) -> str:
    """URDF XML of the 12-DOF biped described by ``params`` (see module doc)."""
    p = params
    torso_centre = (0.0, 0.0, p.torso_com_height)
    pelvis_cube = (_CONNECTOR_SIZE,) * 3
    parts = [
        '<?xml version="1.0"?>\n<robot name="urts_biped">\n',
        _MATERIALS,
        '  <link name="pelvis">\n',
        _inertial(PELVIS_MASS, _box_inertia(PELVIS_MASS, pelvis_cube)),
        _shape("visual", _box((0.06, p.hip_width + 0.04, 0.03)), (0.0, 0.0, -0.5 * p.hip_drop), "dark"),
        "  </link>\n",
    ]
    for side, sign in (("l", 1.0), ("r", -1.0)):
        parts.append(_leg_links(p, side))
        parts.append(_leg_joints(p, side, sign))
    # The torso comes last so that pybullet joint index i is BIPED_JOINT_NAMES[i].
    parts += [
        '  <link name="torso">\n',
        _inertial(p.torso_mass, _box_inertia(p.torso_mass, p.torso_size)),
        _shape("visual", _box(p.torso_size), material="orange"),
        _shape("collision", _box(p.torso_size)),
        "  </link>\n",
        '  <joint name="torso_fixed" type="fixed">\n    <parent link="pelvis"/>\n    <child link="torso"/>\n',
        f'    <origin xyz="{_v(torso_centre)}" rpy="0 0 0"/>\n  </joint>\n',
        "</robot>\n",
    ]
    return "".join(parts)


# --------------------------------------------------------------- quadrotor


def quadrotor_urdf(params: QuadrotorParams = QuadrotorParams()) -> str:
    """URDF XML of the rigid quadrotor described by ``params`` (eq. (3) body)."""
    p = params
    arm = p.arm_length
    body = (0.12, 0.12, 0.05)
    arm_box = (2.0 * arm, 0.02, 0.015)
    collision = (1.2 * arm, 1.2 * arm, 2.0 * QUAD_LANDING_HEIGHT)
    parts = [
        '<?xml version="1.0"?>\n<robot name="urts_quadrotor">\n',
        _MATERIALS,
        '  <link name="base_link">\n',
        _inertial(p.mass, p.inertia),
        _shape("visual", _box(body), material="dark"),
    ]
    for yaw in (45.0, 135.0):
        parts.append(
            f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 {yaw * 3.141592653589793 / 180.0:.6g}"/>\n'
            f'      <geometry>{_box(arm_box)}</geometry>\n      <material name="grey"/>\n    </visual>\n'
        )
    r = arm / 2.0**0.5
    for x, y in ((r, r), (-r, r), (-r, -r), (r, -r)):
        parts.append(_shape("visual", _cylinder(0.4 * arm, 0.005), (x, y, 0.02), "orange"))
    parts += [_shape("collision", _box(collision)), "  </link>\n</robot>\n"]
    return "".join(parts)


# ------------------------------------------------------------------- files


def cache_dir() -> Path:
    """Where generated URDFs live: $URTS_CACHE_DIR, else ~/.cache/urts/urdf."""
    env = os.environ.get("URTS_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "urts" / "urdf"


def _cached_file(prefix: str, text: str) -> str:
    """Write ``text`` once under a content-hash name; safe when processes race.

    The name hashes the XML itself, which is a pure function of the params, so
    it changes whenever the params (or this generator) do.
    """
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = directory / f"{prefix}_{digest}.urdf"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{prefix}_", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as handle:
                handle.write(text)
            os.replace(tmp, path)  # atomic: readers see the whole file or none
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    return str(path)


def biped_urdf_file(params: BipedParams = BipedParams()) -> str:
    """Path of a URDF file of :func:`biped_urdf` (cached, keyed by its content hash)."""
    return _cached_file("biped", biped_urdf(params))


def quadrotor_urdf_file(params: QuadrotorParams = QuadrotorParams()) -> str:
    """Path of a URDF file of :func:`quadrotor_urdf` (cached, keyed by its content hash)."""
    return _cached_file("quadrotor", quadrotor_urdf(params))


__all__ = [
    "PELVIS_MASS",
    "QUAD_LANDING_HEIGHT",
    "biped_urdf",
    "quadrotor_urdf",
    "biped_urdf_file",
    "quadrotor_urdf_file",
    "cache_dir",
]
