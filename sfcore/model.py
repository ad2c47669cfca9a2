"""The arm: a fixed-base serial chain in Pinocchio, its coordinates, limits and dynamics.

A posture ``q`` holds the chain's ``n`` joint angles [rad] or positions [m] (``q``, ``v``, ``a``,
``tau``: shape ``(n,)``); `Arm.pin_q` maps continuous joints to Pinocchio's ``(cos, sin)``. The end
point ``p`` is the tip frame's world position on the output axes, shape ``(m,)`` [m]. URDF checks
are in `sfcore.urdf`, the batched methods in `sfcore.batched`, the compiled chain in
`sfcore.kinematics` and `sfcore.aba`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .aba import ChainDynamics
from .arguments import as_path, as_points, as_vector, optional_name, parse_axes, positive_int
from .batched import BatchedMethods
from .chain import find_frame, reduce_to_chain
from .coordinates import CoordinateMap
from .exceptions import InvalidInertiaError, UnsupportedJointError
from .fixed_order import matmul
from .kinematics import ChainKinematics
from .posture import well_conditioned_posture
from .robots import EXAMPLE_ARMS, example_urdf_path, package_dirs
from .urdf import build_model, check_urdf


class Arm(BatchedMethods):
    """A fixed-base serial arm: its Pinocchio model, tip frame and output axes.

    Build one with `from_urdf` or `from_example`. Joints that are not on the chain
    from the base to the tip (fingers, a second arm) are locked with
    ``pinocchio.buildReducedModel``, so ``n`` counts only the chain's joints.

    Attributes:
        model: The (reduced) Pinocchio model of the chain. Do not modify it.
        data: Its Pinocchio data, used by the single-posture methods.
        n: Number of joints on the chain (= ``model.nv``).
        m: Number of outputs (= ``len(axes)``).
        axes: The output axes, e.g. ``"xy"``.
        tip: Name of the tip frame.
        tip_id: Its frame id in `model`.
        joint_names: Names of the chain's joints, in ``q`` order.
        urdf_path: The URDF the arm came from.
        name: A short name (the robot's name, or the example name).
        full_model: The model before joints were locked (for visual geometry; a joint that
            shares a link's name is renamed ``<name>_joint``, `sfcore.chain.joints_named_apart`).
        locked_joints: Ids, in ``full_model``, of the locked joints.
        reference_q: The full model's configuration at which joints were locked.
        q_home: A default posture, shape ``(n,)`` [rad or m].
        chain: The compiled forward kinematics (`sfcore.kinematics.ChainKinematics`).
        dynamics: The compiled ABA's constants (`sfcore.aba.ChainDynamics`).
    """

    def __init__(
        self,
        full_model: pin.Model,
        tip: str | None = None,
        axes: str = "xyz",
        locked: Mapping[str, float] | None = None,
        urdf_path: Path | None = None,
        name: str | None = None,
        q_home: Sequence[float] | None = None,
        num_threads: int | None = None,
        mimic: set[str] | frozenset[str] = frozenset(),
    ):
        """Wrap a Pinocchio model; most users call `from_urdf` or `from_example`.

        Args:
            full_model: Fixed-base Pinocchio model, possibly with joints off the chain.
            tip: Tip frame name; default: the end of the chain (error if the tree branches).
            axes: Output axes, a non-empty subset of ``"xyz"``.
            locked: Positions [rad or m] at which to lock off-chain joints, by joint name;
                joints not named are locked at Pinocchio's neutral configuration.
            urdf_path: The URDF file, kept for visual geometry.
            name: A short display name.
            q_home: A default posture of the chain, shape ``(n,)``; if omitted, the neutral
                posture, moved off a singularity within the limits
                (`sfcore.posture.well_conditioned_posture`).
            num_threads: Threads for the batched dynamics; default: all cores.
            mimic: Names of mimic joints (refused on the chain: they would move independently).
        """
        self.axes_index = parse_axes(axes)
        self.axes = axes
        self.urdf_path = urdf_path
        self.name = name or full_model.name
        self.num_threads = (os.cpu_count() or 1) if num_threads is None else positive_int(num_threads, "num_threads")

        chain = reduce_to_chain(full_model, tip, locked, mimic)
        self.model, self.tip, self.full_model = chain.model, chain.tip, chain.full_model
        self.locked_joints, self.reference_q = chain.locked_joints, chain.reference_q
        self.data = self.model.createData()
        self.tip_id = find_frame(self.model, self.tip)
        self.n = self.model.nv
        self.m = len(self.axes_index)
        self.joint_names = list(self.model.names)[1:]

        self.chain = ChainKinematics.from_model(self.model, self.tip_id)
        self.dynamics = ChainDynamics.from_model(self.model)
        self.coordinates = CoordinateMap(self.model)
        self._pool: pin.ModelPool | None = None
        if q_home is None:  # the neutral posture, moved off a singularity (sfcore.posture)
            self.q_home = well_conditioned_posture(self.jacobian, self.lower_limits, self.upper_limits)
        else:
            self.q_home = as_vector(q_home, "q_home", self.n)
        self._check_mass_matrix()

    # ----------------------------------------------------------------------------- loaders
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        tip: str | None = None,
        axes: str = "xyz",
        locked: Mapping[str, float] | None = None,
        strict: bool = True,
        **kwargs: Any,
    ) -> Arm:
        """Load a fixed-base arm from a URDF file.

        Args:
            path: URDF file.
            tip: Tip frame name; default: the end of the chain.
            axes: Output axes, a non-empty subset of ``"xyz"``.
            locked: Positions of off-chain joints to lock, by joint name.
            strict: Refuse physically impossible inertias on links that move; with False they
                load with a `UrdfWarning` (on links fixed to the base,
                which cannot affect the dynamics, they always only warn).
            **kwargs: Passed to `Arm` (``name``, ``q_home``, ``num_threads``).

        Raises:
            UrdfNotFoundError: The file does not exist (or is a folder).
            UrdfParseError: The file is not a URDF Pinocchio can read; every problem found is
                listed, with the URDF parser's own reason when it is the one that refuses.
            UnsupportedJointError: A mimic joint (modelled as independent it would be wrong).
            InvalidInertiaError: A negative mass or a non-physical inertia tensor.
            FloatingBaseError: The model has a floating joint.
            UnknownFrameError: ``tip`` is not a frame of the model.
            BranchingTreeError: The tree branches and ``tip`` is None.
        """
        path = as_path(path, "path")
        mimic = check_urdf(path, strict=bool(strict))
        try:
            return cls(build_model(path), tip=tip, axes=axes, locked=locked, urdf_path=path, mimic=mimic,
                       **kwargs)  # type: ignore[arg-type]
        except UnsupportedJointError as exc:
            exc.args = (f"{path}: {exc}", *exc.args[1:])
            raise

    @classmethod
    def from_example(
        cls,
        name: str,
        tip: str | None = None,
        axes: str = "xyz",
        locked: Mapping[str, float] | None = None,
        **kwargs: Any,
    ) -> Arm:
        """Load an arm by name: ``"sr402dd"`` (bundled) or one of example-robot-data's arms.

        ``sfcore.robots.EXAMPLE_ARMS`` lists the curated names (``ur3``, ``ur5``, ``ur10``,
        ``panda``, ``kinova``, ``xarm7``, ``z1``, ``double_pendulum``, ``sr402dd``) with their
        default tip and home posture; any other URDF file example-robot-data ships loads by its
        file name (``"talos_left_arm"``, ``sfcore robots --all``), with the end of its chain as
        the tip, a gripper's jaw locked (`sfcore.chain.default_tip`; a branching tree needs
        ``tip=``).

        Args:
            name: Robot name.
            tip: Tip frame; default: the registry's tip for that robot.
            axes: Output axes; ``"xy"`` is usual for ``sr402dd``.
            locked: Positions of off-chain joints to lock, by joint name.
            **kwargs: Passed to `Arm`.

        Raises:
            UnknownRobotError: ``name`` is not a known arm.
        """
        path = example_urdf_path(name)
        kwargs.setdefault("name", name)
        entry = EXAMPLE_ARMS.get(name)
        if entry is None:  # any other URDF of the package: the end of its chain, sfcore.posture's home
            return cls.from_urdf(path, tip=tip, axes=axes, locked=locked, **kwargs)  # type: ignore[arg-type]
        if optional_name(tip, "tip") in (None, entry.tip):  # the registry's home posture is for its own chain
            kwargs.setdefault("q_home", entry.q_home)
        return cls.from_urdf(path, tip=tip or entry.tip, axes=axes, locked=locked, **kwargs)  # type: ignore[arg-type]

    @classmethod
    def sr402dd(cls, **kwargs: Any) -> Arm:
        """The paper's SR-402DD reference arm, planar outputs ``"xy"``."""
        kwargs.setdefault("axes", "xy")
        return cls.from_example("sr402dd", **kwargs)  # type: ignore[arg-type]

    # ----------------------------------------------------------------------------- setup
    def _check_mass_matrix(self) -> None:
        try:
            np.linalg.cholesky(self.mass(self.q_home))
        except np.linalg.LinAlgError:
            raise InvalidInertiaError(
                "the joint-space inertia matrix is not positive definite at q_home: some joint "
                "moves no mass and no inertia; give the links downstream of it a positive mass"
            ) from None

    # ----------------------------------------------------------------------------- coordinates
    @property
    def continuous_joints(self) -> list[str]:
        """Names of the chain's continuous joints (stored as (cos, sin) by Pinocchio)."""
        return [self.joint_names[i] for i in self.coordinates.continuous_v]

    def pin_q(self, q: np.ndarray) -> np.ndarray:
        """Joint angles ``(..., n)`` [rad or m] to Pinocchio configurations ``(..., model.nq)``
        (`sfcore.coordinates.CoordinateMap`).
        """
        return self.coordinates.to_pin(q)

    def from_pin_q(self, q_pin: np.ndarray) -> np.ndarray:
        """Inverse of `pin_q`: Pinocchio configurations ``(..., nq)`` to angles ``(..., n)``."""
        return self.coordinates.from_pin(q_pin)

    def check_q(self, q: ArrayLike, name: str = "q") -> np.ndarray:
        """Validate one posture: finite, shape ``(n,)``; return it as a float array."""
        return as_vector(q, name, self.n)

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.full(self.n, -np.inf), np.full(self.n, np.inf)
        simple_q, simple_v = self.coordinates.simple_q, self.coordinates.simple_v
        lo[simple_v] = self.model.lowerPositionLimit[simple_q]
        hi[simple_v] = self.model.upperPositionLimit[simple_q]
        # lower == upper (URDFs often write 0 0 for "not given") would freeze the joint: no limit
        unset = lo == hi
        lo[unset], hi[unset] = -np.inf, np.inf
        return lo, hi

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint limits, shape ``(n,)`` [rad or m]; -inf for continuous joints and for
        joints whose URDF limits are equal (``0 0``, the usual way of giving none).
        """
        return self._limits()[0]

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint limits, shape ``(n,)`` [rad or m]; +inf where `lower_limits` is -inf."""
        return self._limits()[1]

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint torque/force limits from the URDF, shape ``(n,)`` [N m or N]."""
        return np.array(self.model.effortLimit, dtype=float)

    # ----------------------------------------------------------------------------- one posture
    def mass(self, q: ArrayLike) -> np.ndarray:
        """Joint-space inertia matrix M(q) by CRBA, eq. (1); shape ``(n, n)`` [kg m^2], symmetric."""
        q = self.check_q(q)
        upper = pin.crba(self.model, self.data, self.pin_q(q))
        return np.triu(upper) + np.triu(upper, 1).T

    def bias(self, q: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Centrifugal and Coriolis torques h(q, v) of eq. (1), gravity excluded; shape ``(n,)`` [N m]."""
        q = self.check_q(q)
        v = self.check_q(v, "v")
        qp = self.pin_q(q)
        nle = pin.nonLinearEffects(self.model, self.data, qp, v).copy()
        return nle - pin.computeGeneralizedGravity(self.model, self.data, qp)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Generalised gravity g(q) of eq. (1); shape ``(n,)`` [N m]."""
        q = self.check_q(q)
        return pin.computeGeneralizedGravity(self.model, self.data, self.pin_q(q)).copy()

    def gravity_jacobian(self, q: ArrayLike) -> np.ndarray:
        """G(q) = dg/dq of eq. (6) from Pinocchio's gravity derivatives; shape ``(n, n)`` [N m/rad]."""
        q = self.check_q(q)
        return np.array(pin.computeGeneralizedGravityDerivatives(self.model, self.data, self.pin_q(q)))

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """J(q) = df/dq of eq. (6): translational tip Jacobian in the world-aligned frame,
        rows restricted to the output axes; shape ``(m, n)`` [m/rad].
        """
        q = self.check_q(q)
        full = pin.computeFrameJacobian(
            self.model, self.data, self.pin_q(q), self.tip_id, pin.LOCAL_WORLD_ALIGNED
        )
        return np.array(full[:3][list(self.axes_index)])

    def position(self, q: ArrayLike) -> np.ndarray:
        """End-point position p = f(q) of eq. (2), shape ``(m,)`` [m]."""
        return self.world_position(q)[list(self.axes_index)]

    def world_position(self, q: ArrayLike) -> np.ndarray:
        """World position of the tip frame, all three axes, shape ``(3,)`` [m]."""
        q = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, self.pin_q(q))
        return np.array(pin.updateFramePlacement(self.model, self.data, self.tip_id).translation)

    def joint_positions(self, q: ArrayLike) -> np.ndarray:
        """World positions of the chain's joint origins and the tip, for drawing the arm.

        Returns:
            Shape ``(n + 1, 3)`` [m]: joints 1..n, then the tip.
        """
        q = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, self.pin_q(q))
        joints = [np.array(self.data.oMi[j].translation) for j in range(1, self.model.njoints)]
        tip = np.array(pin.updateFramePlacement(self.model, self.data, self.tip_id).translation)
        return np.vstack([*joints, tip])

    def embed(self, p: np.ndarray) -> np.ndarray:
        """Place output-axis vectors ``(..., m)`` into 3-D ``(..., 3)``, zeros on the other axes."""
        p = as_points(p, "p", self.m)
        out = np.zeros(p.shape[:-1] + (3,))
        out[..., list(self.axes_index)] = p
        return out

    def jacobian_dot_v(self, q: ArrayLike, v: ArrayLike) -> np.ndarray:
        """The velocity-product term J̇(q, v) v of the tip acceleration, shape ``(m,)`` [m/s^2].

        With it, the end-point acceleration is ``J(q) a + J̇ v``; computed as Pinocchio's
        classical frame acceleration at zero joint acceleration.
        """
        return self._jacobian_dot_v(self.check_q(q), self.check_q(v, "v"))

    def _jacobian_dot_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """`jacobian_dot_v` unchecked, for the core's inner loops (their arrays checked once)."""
        pin.forwardKinematics(self.model, self.data, self.pin_q(q), v, np.zeros(self.n))
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.tip_id, pin.LOCAL_WORLD_ALIGNED)
        return np.array(acc.linear)[list(self.axes_index)]

    def velocity_jacobian(self, q: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂ṗ/∂q of the tip velocity ``ṗ = J(q) v`` at fixed ``v`` (so ``δṗ = H δq + J δv``),
        rows restricted to the output axes; shape ``(m, n)`` [m/(s rad)].

        From Pinocchio's kinematics derivatives in the tip's own frame, turned to the world:
        ``∂(R ν)/∂q_i = R ∂ν/∂q_i + ω_i × ṗ``, ``ω_i`` the world angular Jacobian's column (the
        world-aligned derivatives Pinocchio gives are of the spatial velocity, not of ``ṗ``).
        """
        q, v = self.check_q(q), self.check_q(v, "v")
        pin.computeForwardKinematicsDerivatives(self.model, self.data, self.pin_q(q), v, np.zeros(self.n))
        dnu_dq, dnu_dv = pin.getFrameVelocityDerivatives(self.model, self.data, self.tip_id, pin.LOCAL)
        pin.updateFramePlacements(self.model, self.data)
        rotation = np.array(self.data.oMf[self.tip_id].rotation)
        angular = np.array(pin.getFrameJacobian(self.model, self.data, self.tip_id, pin.LOCAL_WORLD_ALIGNED))[3:]
        p_dot = matmul(rotation, matmul(np.array(dnu_dv)[:3], v[:, None]))[:, 0]  # fixed order: BLAS's last bit moves
        full = matmul(rotation, np.array(dnu_dq)[:3]) + np.cross(angular.T, p_dot).T
        return full[list(self.axes_index)]

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Joint accelerations a = M^-1 (tau - h - g) by ABA; shape ``(n,)`` [rad/s^2]."""
        q = self.check_q(q)
        v = self.check_q(v, "v")
        tau = self.check_q(tau, "tau")
        return pin.aba(self.model, self.data, self.pin_q(q), v, tau).copy()

    def forward_dynamics_derivatives(
        self, q: ArrayLike, v: ArrayLike, tau: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Partial derivatives of the ABA accelerations, from Pinocchio's ABA derivatives.

        Returns:
            ``(da/dq, da/dv, da/dtau = M^-1)``, each shape ``(n, n)`` [1/s^2, 1/s, 1/(kg m^2)];
            ``da/dq`` is with respect to the plain joint angles (Pinocchio's tangent space).
        """
        return self._forward_dynamics_derivatives(self.check_q(q), self.check_q(v, "v"), self.check_q(tau, "tau"))

    def _forward_dynamics_derivatives(self, q: np.ndarray, v: np.ndarray,
                                      tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`forward_dynamics_derivatives` unchecked, for the core's inner loops."""
        da_dq, da_dv, m_inv = pin.computeABADerivatives(self.model, self.data, self.pin_q(q), v, tau)
        m_inv = np.triu(m_inv)  # Pinocchio may fill only the upper triangle
        m_inv += np.triu(m_inv, 1).T
        return np.array(da_dq), np.array(da_dv), m_inv

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> np.ndarray:
        """Joint torques tau = M a + h + g of eq. (1) by RNEA; shape ``(n,)`` [N m]."""
        return self._inverse_dynamics(self.check_q(q), self.check_q(v, "v"), self.check_q(a, "a"))

    def _inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """`inverse_dynamics` unchecked, for the core's inner loops (their arrays checked once)."""
        return pin.rnea(self.model, self.data, self.pin_q(q), v, a).copy()

    # ----------------------------------------------------------------------------- misc
    @property
    def frame_names(self) -> list[str]:
        """Names of all frames of the (reduced) model."""
        return [f.name for f in self.model.frames]

    @property
    def package_dirs(self) -> list[Path]:
        """Folders in which ``package://`` mesh URIs of this arm are resolved."""
        return package_dirs(self.urdf_path)

    def __repr__(self) -> str:
        return f"Arm({self.name!r}, n={self.n}, tip={self.tip!r}, axes={self.axes!r})"
