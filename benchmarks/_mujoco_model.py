"""The same arm in MuJoCo, for the benchmark: built from the arm's URDF and checked against Pinocchio.

Visual and collision geometry are stripped, inertias are taken from the file (not from geoms),
joints off the chain are welded at zero (Pinocchio's neutral posture, where sfcore locks them),
and everything MuJoCo adds beyond rigid-body dynamics is switched off: contacts and other
constraints, joint limits, damping, friction loss and armature. The integrator is MuJoCo's
semi-implicit Euler at the arm's control period, the same scheme as sfcore's. The torque enters
as ``qfrc_applied`` (no actuators) and a site on the tip body feeds a ``framepos`` sensor.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import sfcore


def mujoco_model(arm: sfcore.Arm, dt: float) -> mujoco.MjModel:
    """Build the MuJoCo model of ``arm`` (its chain, off-chain joints welded)."""
    root = ET.parse(arm.urdf_path).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    locked = {arm.full_model.names[j] for j in arm.locked_joints}
    if np.any(arm.reference_q != 0.0):
        raise ValueError("the benchmark's MuJoCo model welds locked joints at zero only")
    for joint in root.iter("joint"):
        if joint.get("name") in locked:
            joint.set("type", "fixed")
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="true", fusestatic="false",
                  inertiafromgeom="false", balanceinertia="false", angle="radian")
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    tip_body = arm.model.frames[arm.model.frames[arm.tip_id].parentFrame].name
    body = spec.body(arm.tip) or spec.body(tip_body)
    if body is None:
        raise ValueError(f"no MuJoCo body for the tip {arm.tip!r}")
    offset = np.zeros(3) if spec.body(arm.tip) else np.asarray(arm.model.frames[arm.tip_id].placement.translation)
    body.add_site(name="sfcore_tip", pos=offset)
    spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="sfcore_tip")
    model = spec.compile()
    model.opt.timestep = dt
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    model.jnt_limited[:] = 0
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.dof_armature[:] = 0.0
    if model.nv != arm.n:
        raise ValueError(f"MuJoCo has nv = {model.nv}, the arm n = {arm.n}")
    return model


def check_equal(arm: sfcore.Arm, model: mujoco.MjModel, seed: int = 0, tol: float = 1e-8) -> float:
    """Largest relative difference of M(q) and q̈ between MuJoCo and Pinocchio at random states;
    raises if it exceeds ``tol``.
    """
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    worst = 0.0
    for _ in range(20):
        q, v, tau = rng.uniform(-1.5, 1.5, (3, arm.n))
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, v, tau
        mujoco.mj_forward(model, data)
        mass = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, mass)
        for ours, theirs in ((arm.mass(q), mass), (arm.forward_dynamics(q, v, tau), data.qacc)):
            worst = max(worst, float(np.abs(ours - theirs).max() / max(1.0, np.abs(ours).max())))
    if worst > tol:
        raise AssertionError(f"MuJoCo and Pinocchio differ by {worst:.2e} (relative) for {arm.name}")
    return worst
