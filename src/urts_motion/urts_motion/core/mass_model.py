"""Whole-body centre of mass of the biped, from the URDF's inertial data.

The LIPM plans the CoM of the whole robot, but the IK needs the pelvis. With
legs that carry 70 % of the mass the two differ by centimetres as the swing
leg moves, so the pelvis is solved for: the link masses and CoM offsets come
from the URDF that the simulator loads (``urts_common.urdf.biped_urdf``), the
link chain of ``kinematics.leg_fk``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, BipedParams
from urts_common.urdf import biped_urdf

from .kinematics import hip_offset


def _xyz(element) -> np.ndarray:
    if element is None or element.get("xyz") is None:
        return np.zeros(3)
    return np.array([float(v) for v in element.get("xyz").split()])


@dataclass(frozen=True)
class MassModel:
    """Masses (kg) and CoM offsets (m, in the link frame) of every link.

    ``body_masses``/``body_offsets``: links fixed to the pelvis (pelvis,
    torso), offsets in the pelvis frame. ``leg_masses``/``leg_offsets``: the
    six children of a leg's joints, in LEG_JOINTS order (the same masses on
    both sides), offsets per side in each link's frame.
    """

    params: BipedParams
    body_masses: np.ndarray
    body_offsets: np.ndarray
    leg_masses: np.ndarray
    leg_offsets: dict

    @property
    def total_mass(self) -> float:
        return float(self.body_masses.sum() + 2 * self.leg_masses.sum())

    @staticmethod
    def from_urdf_text(params: BipedParams, text: str) -> MassModel:
        root = ET.fromstring(text)
        links = {}
        for link in root.findall("link"):
            inertial = link.find("inertial")
            mass = float(inertial.find("mass").get("value")) if inertial is not None else 0.0
            links[link.get("name")] = (mass, _xyz(inertial.find("origin")) if inertial is not None else np.zeros(3))
        joints = {j.get("name"): j for j in root.findall("joint")}
        body_m, body_o = [], []
        for name, (mass, offset) in links.items():
            if name == "pelvis":
                body_m.append(mass), body_o.append(offset)
        for joint in joints.values():
            if joint.get("type") == "fixed" and joint.find("parent").get("link") == "pelvis":
                mass, offset = links[joint.find("child").get("link")]
                body_m.append(mass), body_o.append(_xyz(joint.find("origin")) + offset)
        leg_offsets = {}
        leg_masses = None
        for side, prefix in (("left", "l_"), ("right", "r_")):
            names = [n for n in BIPED_JOINT_NAMES if n.startswith(prefix)]
            children = [links[joints[n].find("child").get("link")] for n in names]
            leg_offsets[side] = np.array([c[1] for c in children])
            masses = np.array([c[0] for c in children])
            leg_masses = masses if leg_masses is None else leg_masses
        return MassModel(params, np.array(body_m), np.array(body_o), leg_masses, leg_offsets)

    @staticmethod
    def from_params(params: BipedParams = BipedParams()) -> MassModel:
        """The model of the URDF that ``urts_common.urdf`` builds from ``params``."""
        return MassModel.from_urdf_text(params, biped_urdf(params))

    @property
    def masses(self) -> np.ndarray:
        """Masses of every link (L,) in the order of ``link_positions``: body links, left leg, right leg."""
        return np.concatenate([self.body_masses, self.leg_masses, self.leg_masses])

    def com(self, pelvis_pos, pelvis_rot, q) -> np.ndarray:
        """Whole-body CoM for pelvis poses (..., 3), (..., 3, 3) and joints q (..., 12)."""
        return com_of_links(self, link_positions(self, pelvis_pos, pelvis_rot, q))


def _rot_y(c, s, v):
    return c * v[0] + s * v[2], v[1], c * v[2] - s * v[0]


def _rot_x(c, s, v):
    return v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]


def _rot_z(c, s, v):
    return c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]


def link_positions(model: MassModel, pelvis_pos, pelvis_rot, q) -> np.ndarray:
    """World CoM of every link (..., L, 3), in the order of ``model.masses``.

    The chain of ``kinematics.leg_fk``, but only the CoM points are carried:
    vectors (one array per axis, both legs at once) rather than 3x3 frames,
    built in the hip-roll link's frame and turned out through the roll, yaw
    and pelvis rotations once. The pelvis solve evaluates this several times
    per pattern; batched products of tiny matrices and strided element access
    were most of its cost, hence joint-first arrays (joint or link, ..., side).
    """
    params = model.params
    pelvis_pos = np.asarray(pelvis_pos, float)
    pelvis_rot = np.asarray(pelvis_rot, float)
    legs = np.moveaxis(np.asarray(q, float).reshape(np.shape(q)[:-1] + (2, 6)), -1, 0)  # (joint, ..., side)
    off = np.stack([model.leg_offsets["left"], model.leg_offsets["right"]])  # (side, link, xyz)
    # The three pitch joints share the y axis: thigh, shank and ankle-pitch
    # link are the roll link turned by the running sums of their angles.
    angles = np.empty(legs.shape)
    angles[:2], angles[5] = legs[:2], legs[5]
    np.cumsum(legs[2:5], axis=0, out=angles[2:5])
    c, s = np.cos(angles), np.sin(angles)
    yaw, roll, thigh, shank, ankle_pitch, ankle_roll = zip(c, s)
    # Link CoMs relative to the hip, in the roll link's frame for links 1..5.
    knee = _rot_y(*thigh, (0.0, 0.0, -params.thigh))
    ankle = [k + v for k, v in zip(knee, _rot_y(*shank, (0.0, 0.0, -params.shank)))]
    points = [
        off[:, 1].T,
        _rot_y(*thigh, off[:, 2].T),
        [k + v for k, v in zip(knee, _rot_y(*shank, off[:, 3].T))],
        [a + v for a, v in zip(ankle, _rot_y(*ankle_pitch, off[:, 4].T))],
        [a + v for a, v in zip(ankle, _rot_y(*ankle_pitch, _rot_x(*ankle_roll, off[:, 5].T)))],
    ]
    vec = [np.empty(legs.shape) for _ in range(3)]  # (link, ..., side) per axis
    for i in range(3):
        vec[i][0] = off[:, 0, i]
        for link, point in enumerate(points, start=1):
            vec[i][link] = point[i]
    vec[0][1:], vec[1][1:], vec[2][1:] = _rot_x(roll[0], roll[1], [v[1:] for v in vec])
    vec = _rot_z(yaw[0], yaw[1], vec)
    # Into the pelvis frame (hip offsets), links in the output order, then the world.
    hips = np.stack([hip_offset(params, "left"), hip_offset(params, "right")])  # (side, xyz)
    batch = legs.shape[1:-1]
    in_pelvis = [np.moveaxis(v + h, 0, -1).reshape(batch + (12,)) for v, h in zip(vec, hips.T)]
    body = model.body_offsets.T  # (xyz, body link)
    n_body = body.shape[1]
    out = np.empty(batch + (n_body + 12, 3))
    for i in range(3):
        row = [pelvis_rot[..., i, j, None] for j in range(3)]
        origin = pelvis_pos[..., i, None]
        out[..., :n_body, i] = origin + row[0] * body[0] + row[1] * body[1] + row[2] * body[2]
        out[..., n_body:, i] = origin + row[0] * in_pelvis[0] + row[1] * in_pelvis[1] + row[2] * in_pelvis[2]
    return out


@dataclass(frozen=True)
class PostureModel:
    """What :func:`posture` needs that does not depend on the joints, as Python floats.

    The CoM is sum m_i p_i / M, and a joint of the chain (``kinematics.leg_fk``) turns every link below it
    alike, so each link's mass moment (kg m) is carried with the masses of the links below it put at the next
    joint: the thigh's is m_thigh c_thigh plus (m_shank + m_ankle + m_foot) at the knee, the shank's m_shank
    c_shank plus (m_ankle + m_foot) at the ankle. ``legs[side]``: those six moments in LEG_JOINTS order, each
    in its own link's frame. ``body_moment``: the body links' plus each leg's whole mass at its hip, in the
    pelvis frame. ``hips[side]``: the hip centre in the pelvis frame.
    """

    params: BipedParams
    total_mass: float
    body_moment: tuple
    hips: dict
    legs: dict

    @staticmethod
    def from_mass_model(model: MassModel) -> PostureModel:
        params, masses = model.params, model.leg_masses
        hips = {side: hip_offset(params, side) for side in ("left", "right")}
        body_moment = model.body_masses @ model.body_offsets + masses.sum() * (hips["left"] + hips["right"])
        below = masses[::-1].cumsum()[::-1]  # mass of each leg link and of those below it
        legs = {}
        for side in ("left", "right"):
            moments = masses[:, None] * model.leg_offsets[side]
            moments[2, 2] -= below[3] * params.thigh
            moments[3, 2] -= below[4] * params.shank
            legs[side] = tuple(map(tuple, moments.tolist()))
        return PostureModel(
            params,
            model.total_mass,
            tuple(body_moment.tolist()),
            {side: tuple(hip.tolist()) for side, hip in hips.items()},
            legs,
        )


_UNIT_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _sum(*vectors) -> tuple:
    return tuple(map(sum, zip(*vectors)))


def _leg_in_pelvis(model: PostureModel, side: str, q) -> tuple:
    """One leg at joints ``q`` (six floats, LEG_JOINTS order) in the pelvis frame, on Python floats.

    Returns the mass moment of its links about its hip (the :class:`PostureModel` moments turned into place),
    the ankle, and the foot rotation's three columns. The chain of ``kinematics.leg_fk``: at the hip, yaw (z)
    then roll (x); the thigh, shank and ankle-pitch link are the roll link turned about the shared y axis by
    the running sums of the pitch angles; the foot is the ankle-pitch link turned by the ankle roll (x).
    Everything below the hip roll is built in the roll link's frame and turned out through roll and yaw once.
    """
    params, moments = model.params, model.legs[side]
    yaw, roll, hip_pitch, knee, ankle_pitch, ankle_roll = q
    shank_angle = hip_pitch + knee
    ankle_angle = shank_angle + ankle_pitch
    # (cos, sin) of each link's turn from the roll link (thigh, shank, ankle-pitch link) or its parent (foot)
    thigh = math.cos(hip_pitch), math.sin(hip_pitch)
    shank = math.cos(shank_angle), math.sin(shank_angle)
    ankle_link = math.cos(ankle_angle), math.sin(ankle_angle)
    foot = math.cos(ankle_roll), math.sin(ankle_roll)
    ankle = _sum(_rot_y(*thigh, (0.0, 0.0, -params.thigh)), _rot_y(*shank, (0.0, 0.0, -params.shank)))
    foot_columns = [_rot_y(*ankle_link, _rot_x(*foot, axis)) for axis in _UNIT_AXES]
    below_roll = _sum(
        moments[1],
        _rot_y(*thigh, moments[2]),
        _rot_y(*shank, moments[3]),
        _rot_y(*ankle_link, _sum(moments[4], _rot_x(*foot, moments[5]))),
    )
    yaw_cs, roll_cs = (math.cos(yaw), math.sin(yaw)), (math.cos(roll), math.sin(roll))

    def out_of_roll_link(v):
        return _rot_z(*yaw_cs, _rot_x(*roll_cs, v))

    moment = _rot_z(*yaw_cs, _sum(moments[0], _rot_x(*roll_cs, below_roll)))
    return moment, _sum(model.hips[side], out_of_roll_link(ankle)), [out_of_roll_link(c) for c in foot_columns]


def posture(model: PostureModel, q, roll: float, pitch: float) -> tuple:
    """Whole-body CoM, ankles and foot rotations of one posture, on Python floats.

    The pelvis is at the origin, turned by R = Ry(pitch) Rx(roll) (``urts_common.frames.rotation_from_euler``
    without yaw), ``q`` twelve floats in BIPED_JOINT_NAMES order. The single-sample counterpart of
    :meth:`MassModel.com` and ``kinematics.leg_fk``: the balance stabilizer evaluates two postures a period,
    where numpy's per-call overhead on those tiny arrays was most of the cost. Since the pelvis is at the
    origin, the posture is built in the pelvis frame and only turned by R. Returns ``(com, {side: ankle},
    {side: foot rotation})``, the rotations as rows (``rot[i][j]``).
    """
    cos_roll, sin_roll, cos_pitch, sin_pitch = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)

    def tilted(v):
        return _rot_y(cos_pitch, sin_pitch, _rot_x(cos_roll, sin_roll, v))

    moment, ankles, feet = model.body_moment, {}, {}
    for side, joints in (("left", q[:6]), ("right", q[6:])):
        leg_moment, ankle, foot_columns = _leg_in_pelvis(model, side, joints)
        moment = _sum(moment, leg_moment)
        ankles[side] = tilted(ankle)
        feet[side] = tuple(zip(*map(tilted, foot_columns)))
    return tilted([m / model.total_mass for m in moment]), ankles, feet


def com_of_links(model: MassModel, links: np.ndarray) -> np.ndarray:
    """Whole-body CoM (..., 3) from the link CoMs of ``link_positions``."""
    return links.swapaxes(-1, -2) @ model.masses / model.total_mass


def multibody_zmp(model: MassModel, links: np.ndarray, dt: float, gravity: float = 9.81) -> np.ndarray:
    """ZMP of eq. (5) over a sampled motion (K, 2) from its link CoMs (K, L, 3) (``link_positions``).

    Link accelerations by finite differences. The link rotational-inertia
    terms I_i Omega_i'' are left out: with leg links of 1e-4..1e-3 kg m^2
    they move the ZMP by well under a millimetre here, while the point-mass
    terms are what makes the multibody ZMP differ from the cart-table one.
    """
    m = model.masses
    acc = np.gradient(np.gradient(links, dt, axis=0), dt, axis=0)
    fz = m * (acc[..., 2] + gravity)  # (K, L)
    den = fz.sum(axis=-1)
    x = (fz * links[..., 0] - m * acc[..., 0] * links[..., 2]).sum(axis=-1) / den
    y = (fz * links[..., 1] - m * acc[..., 1] * links[..., 2]).sum(axis=-1) / den
    return np.column_stack([x, y])
