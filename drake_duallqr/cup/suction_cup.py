"""A vacuum suction cup: seal detection, chamber pressure, grasp latch and holding wrench.

Used in the ``grasp`` preset with a DISCRETE MultibodyPlant holding the arm + cup
(:func:`drake_duallqr.ur5e.plant.add_ur5e`) and the apple pendulum
(:func:`drake_duallqr.models.add_apple_pendulum`). Frames: ``E`` the cup mouth (the
``tool`` frame; the cup points along ``-Y_E``), ``T`` the apple's ``target`` frame (its
surface point, ``+Y_T`` the outward normal there), ``C`` the apple centre
(``p_TC = -r Y_T``).

Physics (every number is a field of :class:`~drake_duallqr.cup.params.SuctionCupParams`)
----------------------------------------------------------------
* **Seal** (geometric, evaluated from the body poses). With ``v = p_WC - p_WE`` and the
  cup axis ``a = -Y_E`` (unit, pointing out of the mouth), a seal exists when all of

  - the apple is in front of the mouth: ``v . a > 0``;
  - lateral misalignment: distance from C to the axis line ``|v - (v.a) a| <=
    max_lateral = 0.01 m`` (the paper's ~1 cm tolerance);
  - the mouth is at the surface: ``| |v| - r | <= max_gap = 0.005 m``;
  - roughly normal: angle between ``a`` and ``v`` ``<= max_tilt = 25 deg``. (On the
    sphere the lateral limit alone implies ``<= asin(0.01 / 0.04) = 14.5 deg`` at the
    surface; the tilt limit matters when ``max_lateral`` is raised.)

  Once grasped the cup counts as sealed regardless of geometry (the apple is held).
* **Chamber pressure** ``p`` (bar, discrete state, updated every ``period_s`` by the
  exact first-order step ``p <- p_goal + (p - p_goal) exp(-period_s / tau)``):
  sealed: ``p_goal = vacuum_bar = 0.3``, ``tau = seal_time_constant = 0.1 s``; unsealed:
  ``p_goal = ambient_bar = 1.0``, ``tau = leak_time_constant = 0.02 s``. From ambient a
  continuous seal reaches 0.9 bar after ``0.1 ln(0.7 / 0.6) = 15.4 ms``.
* **Grasp latch** (discrete state, 0/1): set when the updated ``p < grasp_threshold_bar
  = 0.9`` (the paper's threshold); it never clears (until the Context is reset). At the
  latching update the pose of T in E is stored (``X_EH``, see ``hold_at_grasp_pose``).
* **Suction force** while sealed (or grasped): magnitude ``suction_efficiency *
  (ambient_bar - p) * 1e5 Pa/bar * pi r_mouth^2``; with ``r_mouth = 0.0175 m`` the
  area is 9.62e-4 m^2, the full pressure-difference force at 0.3 bar is 67 N, and the
  default ``suction_efficiency = 0.1`` makes it 6.7 N (0.96 N at 0.9 bar). The factor
  stands for the part of the pressure force not borne by the cup lip (which in reality
  carries nearly all of it). It acts on the apple at C, directed from C to the mouth.
* **Holding spring** once grasped: a 6-DoF spring-damper between T and the hold frame
  ``H = E * X_EH`` (``X_EH`` = the pose of T in E at the latching update when
  ``hold_at_grasp_pose``, else identity: T pulled onto E). At T's origin, in the world:
  ``f = -k (p_WT - p_WH) - d (v_WT - v_WH)``, ``tau = -k_r theta_W - d_r (w_WA - w_WB)``
  with ``theta_W`` the rotation vector of ``R_HT`` expressed in W;
  ``k = hold_stiffness = 2000 N/m``, ``d = hold_damping = 40 N s/m`` (critical for the
  0.2 kg apple, natural frequency 100 rad/s), ``k_r = 5 N m/rad``, ``d_r = 0.1 N m s/rad``
  (critical for the apple's 4.5e-4 kg m^2 about T). The plant applies external forces
  explicitly, so keep ``sqrt(k / m) * time_step << 2`` (0.083 at 1200 Hz).
* **Reaction**: with ``react_on_tool`` (default) the equal and opposite wrench (same
  line of action) acts on the body of the tool frame, applied at the mouth E, so the
  pair conserves momentum; otherwise only the apple is pushed.
* **Misaligned contact** is not modelled here: the plant's own contact between the cup
  and apple collision geometries pushes the apple away. The cup is rigid, so in the
  grasp experiment every grasp sealed at the first contact; the compliant cup is
  :class:`~drake_duallqr.cup.bellows_cup.BellowsCup`.

Ports
-----
Inputs
  body_poses : abstract ``list[RigidTransform]`` (``plant.get_body_poses_output_port()``).
  body_spatial_velocities : abstract ``list[SpatialVelocity]``
      (``plant.get_body_spatial_velocities_output_port()``).
Outputs
  pressure : BasicVector(1), chamber pressure (bar); state output.
  grasped : BasicVector(1), 0 or 1; state output.
  sealed : BasicVector(1), 0 or 1, the seal condition now (direct feedthrough).
  applied_spatial_force : abstract ``list[ExternallyAppliedSpatialForce]`` of length 2,
      ``[on the apple body at C, on the tool body at E]`` (zero when inactive), for
      ``plant.get_applied_spatial_force_input_port()``.

State (discrete, three groups): pressure (1), grasped (1), ``X_EH`` (12:
``p_EH`` then ``R_EH`` column-major).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from drake_duallqr.cup.geometry import seal_geometry
from drake_duallqr.cup.params import PASCAL_PER_BAR, SuctionCupParams

__all__ = ["SuctionCup", "add_suction_cup"]


class SuctionCup(LeafSystem):
    """Vacuum suction cup on the arm's ``tool`` frame acting on the apple (see module doc).

    Parameters
    ----------
    plant : the finalised MultibodyPlant the poses come from and the forces go to.
    tool_frame : the cup-mouth frame E (``ur5e.plant.tool_frame(plant)``); the cup axis is
        ``-Y_E``. Must be fixed to its body.
    target_frame : the apple's ``target`` frame T (``models.target_frame(plant)``); the
        apple centre is at ``-apple_radius`` along ``Y_T``. Must be fixed to its body.
    period_s : update period of the pressure and the grasp latch (s); tie it to the
        plant's time step.
    params : :class:`SuctionCupParams`.

    Ports: inputs ``body_poses``, ``body_spatial_velocities``; outputs ``pressure`` (1),
    ``grasped`` (1), ``sealed`` (1), ``applied_spatial_force`` (list of 2); see the module
    docstring.
    """

    def __init__(self, plant, tool_frame, target_frame, period_s, params=None):
        super().__init__()
        params = SuctionCupParams() if params is None else params
        if not isinstance(params, SuctionCupParams):
            raise ValueError(f"params must be a SuctionCupParams, got {type(params)!r}")
        period_s = float(period_s)
        if not (np.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s must be finite and > 0, got {period_s}")
        if not plant.is_finalized():
            raise ValueError("SuctionCup needs a finalised MultibodyPlant")
        for frame in (tool_frame, target_frame):
            if plant.GetFrameByName(frame.name(), frame.model_instance()).index() != frame.index():
                raise ValueError(f"frame {frame.name()!r} does not belong to the plant")
        self._params = params

        # Constant geometry, resolved once.
        # B: the body of the tool frame; A: the apple body.
        self._B_index = tool_frame.body().index()
        self._A_index = target_frame.body().index()
        if self._B_index == self._A_index:
            raise ValueError("tool_frame and target_frame are on the same body")
        self._tool_body_index = int(self._B_index)  # into the plant's per-body lists
        self._apple_body_index = int(self._A_index)
        self._X_BE = tool_frame.GetFixedPoseInBodyFrame()
        self._X_AT = target_frame.GetFixedPoseInBodyFrame()
        self._p_BE = self._X_BE.translation().copy()
        self._p_AC = self._X_AT.translation() - params.apple_radius * (self._X_AT.rotation().matrix()[:, 1])

        # Per-update constants of the exact first-order pressure step.
        self._decay_sealed = float(np.exp(-period_s / params.seal_time_constant))
        self._decay_leak = float(np.exp(-period_s / params.leak_time_constant))
        self._force_per_bar = params.suction_efficiency * PASCAL_PER_BAR * np.pi * params.mouth_radius**2
        # Beyond this distance from the mouth the apple can neither seal nor feel suction.
        self._far_sq = (params.apple_radius + params.max_gap + 0.01) ** 2
        self._no_forces = []
        for index, p_Bq in ((self._A_index, self._p_AC), (self._B_index, self._p_BE)):
            f = ExternallyAppliedSpatialForce()
            f.body_index = index
            f.p_BoBq_B = p_Bq
            f.F_Bq_W = SpatialForce(np.zeros(3), np.zeros(3))
            self._no_forces.append(f)

        # Ports.
        self._body_poses_port = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._body_velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._pressure_index = self.DeclareDiscreteState(np.array([params.ambient_bar]))
        self._grasped_index = self.DeclareDiscreteState(np.zeros(1))
        X_EH0 = np.concatenate([np.zeros(3), np.eye(3).ravel(order="F")])
        self._X_EH_index = self.DeclareDiscreteState(X_EH0)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period_s, offset_sec=0.0, update=self._update)
        self._pressure_port = self.DeclareStateOutputPort("pressure", self._pressure_index)
        self._grasped_port = self.DeclareStateOutputPort("grasped", self._grasped_index)
        self._sealed_port = self.DeclareVectorOutputPort(
            "sealed",
            1,
            self._calc_sealed,
            prerequisites_of_calc={
                self._body_poses_port.ticket(),
                self.discrete_state_ticket(self._grasped_index),
            },
        )
        self._force_port = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()] * 2),
            self._calc_forces,
            prerequisites_of_calc={
                self._body_poses_port.ticket(),
                self._body_velocities_port.ticket(),
                self.xd_ticket(),
            },
        )

    # ------------------------------------------------------------------ ports

    def get_body_poses_input_port(self):
        return self._body_poses_port

    def get_body_spatial_velocities_input_port(self):
        return self._body_velocities_port

    def get_pressure_output_port(self):
        return self._pressure_port

    def get_grasped_output_port(self):
        return self._grasped_port

    def get_sealed_output_port(self):
        return self._sealed_port

    def get_applied_spatial_force_output_port(self):
        return self._force_port

    @property
    def params(self) -> SuctionCupParams:
        return self._params

    # ------------------------------------------------------------ state access

    def set_state(self, context, pressure=None, grasped=None, X_EH=None) -> None:
        """Overwrite (parts of) the discrete state, e.g. to start a test mid-grasp.

        ``X_EH`` is a RigidTransform (the hold pose of T in E).
        """
        if pressure is not None:
            context.get_mutable_discrete_state(self._pressure_index).SetAtIndex(0, float(pressure))
        if grasped is not None:
            context.get_mutable_discrete_state(self._grasped_index).SetAtIndex(0, 1.0 if grasped else 0.0)
        if X_EH is not None:
            context.get_mutable_discrete_state(self._X_EH_index).SetFromVector(
                np.concatenate([X_EH.translation(), X_EH.rotation().matrix().ravel(order="F")])
            )

    def get_X_EH(self, context) -> RigidTransform:
        """The latched hold pose of T in E (identity before the grasp)."""
        v = context.get_discrete_state(self._X_EH_index).value()
        return RigidTransform(RotationMatrix(v[3:].reshape(3, 3, order="F")), v[:3])

    # ------------------------------------------------------------------ maths

    def _frames(self, poses):
        """``X_WB`` (tool body), ``X_WE``, ``X_WA`` (apple body) and ``p_WC``."""
        X_WB = poses[self._tool_body_index]
        X_WA = poses[self._apple_body_index]
        X_WE = X_WB @ self._X_BE
        return X_WB, X_WE, X_WA, X_WA @ self._p_AC

    def _far(self, X_WE, p_WC) -> bool:
        """The apple centre is beyond any seal (and any suction) from the mouth."""
        d = X_WE.translation() - p_WC
        return d @ d > self._far_sq

    def _geometric_seal(self, X_WE, p_WC) -> bool:
        p = self._params
        a_W = -X_WE.rotation().matrix()[:, 1]
        along, lateral, gap, tilt = seal_geometry(X_WE.translation(), a_W, p_WC, p.apple_radius)
        return along > 0.0 and lateral <= p.max_lateral and abs(gap) <= p.max_gap and tilt <= p.max_tilt

    # ------------------------------------------------------------------ events

    def _update(self, context, discrete_state):
        p = self._params
        poses = self._body_poses_port.Eval(context)
        _, X_WE, X_WA, p_WC = self._frames(poses)
        pressure = context.get_discrete_state(self._pressure_index).GetAtIndex(0)
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        if not grasped and pressure == p.ambient_bar and self._far(X_WE, p_WC):
            return  # nothing can seal and nothing changes: the state already holds it
        if grasped or self._geometric_seal(X_WE, p_WC):
            goal, decay = p.vacuum_bar, self._decay_sealed
        else:
            goal, decay = p.ambient_bar, self._decay_leak
        pressure = goal + (pressure - goal) * decay
        discrete_state.get_mutable_vector(self._pressure_index).SetAtIndex(0, pressure)
        if not grasped and pressure < p.grasp_threshold_bar:
            discrete_state.get_mutable_vector(self._grasped_index).SetAtIndex(0, 1.0)
            X_EH = X_WE.InvertAndCompose(X_WA @ self._X_AT) if p.hold_at_grasp_pose else RigidTransform()
            discrete_state.get_mutable_vector(self._X_EH_index).SetFromVector(
                np.concatenate([X_EH.translation(), X_EH.rotation().matrix().ravel(order="F")])
            )

    # ------------------------------------------------------------------- calc

    def _calc_sealed(self, context, output):
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        if grasped:
            output.SetAtIndex(0, 1.0)
            return
        _, X_WE, _, p_WC = self._frames(self._body_poses_port.Eval(context))
        output.SetAtIndex(0, 1.0 if self._geometric_seal(X_WE, p_WC) else 0.0)

    def _calc_forces(self, context, output):
        p = self._params
        poses = self._body_poses_port.Eval(context)
        X_WB, X_WE, X_WA, p_WC = self._frames(poses)
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        if not grasped and self._far(X_WE, p_WC):
            output.set_value(self._no_forces)  # the common case, far from the apple: no work
            return
        f_W = np.zeros(3)  # on the apple, at C
        tau_W = np.zeros(3)  # on the apple, about C
        p_WE = X_WE.translation()
        if grasped or self._geometric_seal(X_WE, p_WC):
            pressure = context.get_discrete_state(self._pressure_index).GetAtIndex(0)
            magnitude = self._force_per_bar * max(p.ambient_bar - pressure, 0.0)
            r = p_WE - p_WC
            norm = np.sqrt(r @ r)
            if norm > 1e-12:
                f_W += (magnitude / norm) * r
        if grasped:
            velocities = self._body_velocities_port.Eval(context)
            V_WA = velocities[self._apple_body_index]
            V_WB = velocities[self._tool_body_index]
            X_WH = X_WE @ self.get_X_EH(context)
            X_WT = X_WA @ self._X_AT
            p_WT, p_WH = X_WT.translation(), X_WH.translation()
            w_WA, w_WB = V_WA.rotational(), V_WB.rotational()
            v_WT = V_WA.translational() + np.cross(w_WA, p_WT - X_WA.translation())
            v_WH = V_WB.translational() + np.cross(w_WB, p_WH - X_WB.translation())
            f_hold = -p.hold_stiffness * (p_WT - p_WH) - p.hold_damping * (v_WT - v_WH)
            R_WH = X_WH.rotation()
            angle_axis = (R_WH.inverse() @ X_WT.rotation()).ToAngleAxis()
            theta_W = R_WH.matrix() @ (angle_axis.angle() * angle_axis.axis())
            tau_hold_T = -p.hold_rotational_stiffness * theta_W - p.hold_rotational_damping * (w_WA - w_WB)
            f_W += f_hold
            tau_W += tau_hold_T + np.cross(p_WT - p_WC, f_hold)  # shift T -> C
        on_apple = ExternallyAppliedSpatialForce()
        on_apple.body_index = self._A_index
        on_apple.p_BoBq_B = self._p_AC
        on_apple.F_Bq_W = SpatialForce(tau_W, f_W)
        on_tool = ExternallyAppliedSpatialForce()
        on_tool.body_index = self._B_index
        on_tool.p_BoBq_B = self._p_BE
        if p.react_on_tool:
            # Equal and opposite, moved from C to E (same line of action).
            on_tool.F_Bq_W = SpatialForce(-(tau_W + np.cross(p_WC - p_WE, f_W)), -f_W)
        else:
            on_tool.F_Bq_W = SpatialForce(np.zeros(3), np.zeros(3))
        output.set_value([on_apple, on_tool])


def add_suction_cup(
    builder, plant, tool_frame, target_frame, period_s, params=None, name="suction_cup", connect_forces=True
) -> SuctionCup:
    """Add a :class:`SuctionCup` to ``builder`` and wire it to ``plant``.

    Connects the plant's body poses and spatial velocities to the cup and, with
    ``connect_forces``, the cup's ``applied_spatial_force`` to the plant's
    ``applied_spatial_force`` input (leave it False if something else must share that
    port). Returns the cup.
    """
    cup = builder.AddSystem(SuctionCup(plant, tool_frame, target_frame, period_s, params))
    cup.set_name(name)
    builder.Connect(plant.get_body_poses_output_port(), cup.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(), cup.get_body_spatial_velocities_input_port())
    if connect_forces:
        builder.Connect(cup.get_applied_spatial_force_output_port(), plant.get_applied_spatial_force_input_port())
    return cup
