"""Whole-body centre of mass of the biped, from the URDF's inertial data.

The LIPM plans the CoM of the whole robot, but the IK needs the pelvis. With
legs that carry 70 % of the mass the two differ by centimetres as the swing
leg moves, so the pelvis is solved for: the link masses and CoM offsets come
from the URDF that the simulator loads (``urts_common.urdf.biped_urdf``), the
link frames from ``kinematics.leg_fk``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, BipedParams
from urts_common.urdf import biped_urdf

from .kinematics import leg_fk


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
    def from_urdf_text(params: BipedParams, text: str) -> "MassModel":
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
    def from_params(params: BipedParams = BipedParams()) -> "MassModel":
        """The model of the URDF that ``urts_common.urdf`` builds from ``params``."""
        return MassModel.from_urdf_text(params, biped_urdf(params))

    def com(self, pelvis_pos, pelvis_rot, q) -> np.ndarray:
        """Whole-body CoM for pelvis poses (..., 3), (..., 3, 3) and joints q (..., 12)."""
        pelvis_pos = np.asarray(pelvis_pos, float)
        pelvis_rot = np.asarray(pelvis_rot, float)
        q = np.asarray(q, float)
        weighted = pelvis_pos * self.body_masses.sum() + np.einsum(
            "...ij,bj,b->...i", pelvis_rot, self.body_offsets, self.body_masses
        )
        for side, sl in (("left", slice(0, 6)), ("right", slice(6, 12))):
            frames = leg_fk(self.params, side, q[..., sl], pelvis_pos, pelvis_rot)
            link_com = frames.positions + np.einsum("...lij,lj->...li", frames.rotations, self.leg_offsets[side])
            weighted = weighted + np.einsum("...li,l->...i", link_com, self.leg_masses)
        return weighted / self.total_mass


def link_positions(model: MassModel, pelvis_pos, pelvis_rot, q) -> tuple:
    """World CoM of every link (..., L, 3) and the masses (L,), body links first."""
    pelvis_pos = np.asarray(pelvis_pos, float)
    pelvis_rot = np.asarray(pelvis_rot, float)
    parts = [pelvis_pos[..., None, :] + np.einsum("...ij,bj->...bi", pelvis_rot, model.body_offsets)]
    masses = [model.body_masses]
    for side, sl in (("left", slice(0, 6)), ("right", slice(6, 12))):
        frames = leg_fk(model.params, side, np.asarray(q, float)[..., sl], pelvis_pos, pelvis_rot)
        parts.append(frames.positions + np.einsum("...lij,lj->...li", frames.rotations, model.leg_offsets[side]))
        masses.append(model.leg_masses)
    return np.concatenate(parts, axis=-2), np.concatenate(masses)


def multibody_zmp(model: MassModel, pelvis_pos, pelvis_rot, q, dt: float, gravity: float = 9.81) -> np.ndarray:
    """ZMP of eq. (5) over a sampled motion (K, 2), link accelerations by finite differences.

    The link rotational-inertia terms I_i Omega_i'' are left out: with leg
    links of 1e-4..1e-3 kg m^2 they move the ZMP by well under a millimetre
    here, while the point-mass terms are what makes the multibody ZMP differ
    from the cart-table one.
    """
    pos, m = link_positions(model, pelvis_pos, pelvis_rot, q)
    acc = np.gradient(np.gradient(pos, dt, axis=0), dt, axis=0)
    fz = m * (acc[..., 2] + gravity)  # (K, L)
    den = fz.sum(axis=-1)
    x = (fz * pos[..., 0] - m * acc[..., 0] * pos[..., 2]).sum(axis=-1) / den
    y = (fz * pos[..., 1] - m * acc[..., 1] * pos[..., 2]).sum(axis=-1) / den
    return np.column_stack([x, y])
