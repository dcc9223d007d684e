"""Whole-body centre of mass of the biped, from the URDF's inertial data.

The LIPM plans the CoM of the whole robot, but the IK needs the pelvis. With
legs that carry 70 % of the mass the two differ by centimetres as the swing
leg moves, so the pelvis is solved for: the link masses and CoM offsets come
from the URDF that the simulator loads (``urts_common.urdf.biped_urdf``), the
link chain of ``kinematics.leg_fk``.
"""

from __future__ import annotations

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
