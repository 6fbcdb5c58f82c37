"""BellowsCup: the chamber, the seal, the suction force and the contact count of the
compliant bellows cup built by :func:`~drake_duallqr.cup.bellows.add_bellows`.

The plant does the mechanics: the lip body on its bending and compressing bellows
touches the apple through point contact, tilts and springs back. This system reads the
lip's pose and decides what the air does (every number is a field of
:class:`~drake_duallqr.cup.params.BellowsCupParams`):

* **Seal**: the lip ring sits on the apple (:func:`~drake_duallqr.cup.geometry.lip_ring_gaps`:
  its nearest point within ``lip_reach`` of the surface, every point within
  ``lip_tolerance``). A misaligned lip touches on one side only and does not seal; a
  lip that has tilted until its axis points at the apple centre does.
* **Chamber pressure** ``p`` (bar), every ``period_s`` the exact first-order step
  ``p <- p_goal + (p - p_goal) exp(-period_s / tau)``: sealed, ``p_goal = vacuum_bar``
  and ``tau = seal_time_constant`` (0.4 bar, 0.1 s: from ambient 18 ms to 0.9 bar);
  open, ``p_goal = ambient_bar``, ``tau = leak_time_constant``. While sealed the
  bellows also pumps: ``p <- p (1 - A dx / V)`` for the step's compression ``dx``
  (``A = suction_area``, ``V = chamber_volume``), the pressure capped at ambient (the air
  lifts the lip). A contact shorter than the evacuation, a bellows pressed fast or a
  lip that chatters on the apple does not grasp.
* **Grasp**: latched when ``p < grasp_threshold_bar`` (0.9, the paper's); from then on
  the chamber counts as sealed (the paper stopped the arm at the grasp).
* **Suction force** while sealed: ``(ambient_bar - p) 1e5 suction_area`` on the apple at
  its centre towards the lip's centre, and the reaction on the cup mount at that point
  (same line of action): the atmosphere pushes the apple into the cup and the bellows
  contracts under it, as a real one does (the datasheet's stroke at its rated vacuum).
  After the grasp it acts while the ring is within ``2 lip_tolerance`` of the apple.
* **Contacts before the seal**: the plant's contact results between the apple and the
  robot (arm, mount, bellows) are read every step near the apple; a contact episode ends
  after ``contact_debounce_s`` without touching. ``contacts`` counts the episodes begun
  before the grasp, ``bounces`` those that ended before it (the apple left the cup),
  with the longest and the total episode duration. Frozen at the grasp.
* **Cost**: far from the apple (the apple centre more than 5.6 cm plus a 2 cm margin from
  the segment flange-lip, checked every ``gate_every`` steps, the control period) an
  update reads two state values and returns, and the force output is a constant.

Ports
-----
Inputs: ``body_poses`` (abstract ``list[RigidTransform]``), ``contact_results``
(abstract ``ContactResults``; the plant's output ports are sampled, so no feedthrough),
``bellows_state`` (6: the bellows instance's positions and velocities, the axial last).
Outputs: ``pressure`` (1, bar), ``grasped`` (1, 0/1), ``contact_book`` (8, below) state
outputs; ``sealed`` (1, the seal test now); ``applied_spatial_force`` (abstract list of
2: on the apple at its centre, on the mount).

State: pressure (1), grasped (1), the contact book (8): ``[near, in_contact,
t_last_touch, t_contact_start, contacts, bounces, longest_contact_s, contact_time_s]``.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ContactResults, ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from drake_duallqr.cup.geometry import lip_ring_gaps, lip_seal, segment_distance
from drake_duallqr.cup.params import PASCAL_PER_BAR, BellowsCupParams, pressure_decays

__all__ = ["BOOK", "BellowsCup"]

#: Names of the contact book's entries, in order.
BOOK = (
    "near",
    "in_contact",
    "t_last_touch",
    "t_contact_start",
    "contacts",
    "bounces",
    "longest_contact_s",
    "contact_time_s",
)
_NEAR, _IN, _LAST, _START, _CONTACTS, _BOUNCES, _LONGEST, _TOTAL = range(len(BOOK))
_GATE_MARGIN = 0.02  # m: more than the apple and the cup close in one control period


class BellowsCup(LeafSystem):
    """The bellows cup's air and bookkeeping (see the module docstring).

    Parameters
    ----------
    plant : the finalised MultibodyPlant.
    bellows : :class:`~drake_duallqr.cup.bellows.Bellows` (its lip body, mount and params).
    target_frame : the apple's ``target`` frame T (apple centre at ``-apple_radius Y_T``).
    robot_bodies : BodyIndex values whose contact with the apple counts.
    period_s : update period (the plant's time step).
    gate_every : steps between two checks of the distance to the apple (default 10).
    """

    def __init__(self, plant, bellows, target_frame, robot_bodies, period_s: float, gate_every: int = 10):
        super().__init__()
        p = bellows.params
        if not isinstance(p, BellowsCupParams):
            raise ValueError(f"bellows.params must be a BellowsCupParams, got {type(p)!r}")
        period_s = float(period_s)
        if not (np.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s must be finite and > 0, got {period_s}")
        if not (isinstance(gate_every, int) and gate_every >= 1):
            raise ValueError(f"gate_every must be a positive integer, got {gate_every!r}")
        self._params, self._h, self._gate_every = p, period_s, gate_every
        self._lip = int(bellows.lip.index())
        mount = bellows.root.body()
        self._mount_index = mount.index()
        self._mount = int(mount.index())
        self._apple_index = target_frame.body().index()
        self._apple = int(self._apple_index)
        X_AT = target_frame.GetFixedPoseInBodyFrame()
        self._p_AC = X_AT.translation() - p.apple_radius * X_AT.rotation().matrix()[:, 1]
        self._robot = frozenset(int(i) for i in robot_bodies)
        self._decay_sealed, self._decay_leak = pressure_decays(period_s, p)
        self._newton_per_bar = PASCAL_PER_BAR * p.suction_area
        self._near_distance = p.apple_radius + p.lip_outer_radius + _GATE_MARGIN
        self._no_forces = [
            self._force(self._apple_index, self._p_AC, np.zeros(3)),
            self._force(self._mount_index, np.zeros(3), np.zeros(3)),
        ]

        self._poses_port = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._contacts_port = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self._bellows_port = self.DeclareVectorInputPort("bellows_state", 6)
        self._pump = period_s * p.suction_area / p.chamber_volume  # per unit of compression speed (s/m)
        self._pressure_index = self.DeclareDiscreteState(np.array([p.ambient_bar]))
        self._grasped_index = self.DeclareDiscreteState(np.zeros(1))
        self._book_index = self.DeclareDiscreteState(np.zeros(len(BOOK)))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period_s, offset_sec=0.0, update=self._update)
        self._pressure_port = self.DeclareStateOutputPort("pressure", self._pressure_index)
        self._grasped_port = self.DeclareStateOutputPort("grasped", self._grasped_index)
        self._book_port = self.DeclareStateOutputPort("contact_book", self._book_index)
        self._sealed_port = self.DeclareVectorOutputPort(
            "sealed", 1, self._calc_sealed, prerequisites_of_calc={self._poses_port.ticket(), self.xd_ticket()}
        )
        self._force_port = self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()] * 2),
            self._calc_forces,
            prerequisites_of_calc={self._poses_port.ticket(), self.xd_ticket()},
        )

    # ------------------------------------------------------------------ ports
    def get_body_poses_input_port(self):
        return self._poses_port

    def get_contact_results_input_port(self):
        return self._contacts_port

    def get_bellows_state_input_port(self):
        return self._bellows_port

    def get_pressure_output_port(self):
        return self._pressure_port

    def get_grasped_output_port(self):
        return self._grasped_port

    def get_contact_book_output_port(self):
        return self._book_port

    def get_sealed_output_port(self):
        return self._sealed_port

    def get_applied_spatial_force_output_port(self):
        return self._force_port

    @property
    def params(self) -> BellowsCupParams:
        return self._params

    def set_state(self, context, pressure=None, grasped=None) -> None:
        """Reset (parts of) the state: the chamber, the latch; the contact book is cleared."""
        if pressure is not None:
            context.get_mutable_discrete_state(self._pressure_index).SetAtIndex(0, float(pressure))
        if grasped is not None:
            context.get_mutable_discrete_state(self._grasped_index).SetAtIndex(0, 1.0 if grasped else 0.0)
        context.get_mutable_discrete_state(self._book_index).SetFromVector(np.zeros(len(BOOK)))

    def book(self, context) -> dict:
        """The contact book as ``{name: value}`` (see :data:`BOOK`)."""
        return dict(zip(BOOK, context.get_discrete_state(self._book_index).value().tolist()))

    # ------------------------------------------------------------------ maths
    @staticmethod
    def _force(body_index, p_BoBq_B, f_W):
        f = ExternallyAppliedSpatialForce()
        f.body_index, f.p_BoBq_B, f.F_Bq_W = body_index, p_BoBq_B, SpatialForce(np.zeros(3), f_W)
        return f

    def _geometry(self, poses):
        """``(X_WL, p_WC, gaps)`` with ``gaps = (h, e, near, far)`` of the lip ring."""
        p = self._params
        X_WL = poses[self._lip]
        p_WC = poses[self._apple] @ self._p_AC
        gaps = lip_ring_gaps(
            X_WL.translation(), X_WL.rotation().matrix()[:, 2], p_WC, p.seal_radius, p.apple_radius, p.lip_sphere_radius
        )
        return X_WL, p_WC, gaps

    def _touching(self, context) -> bool:
        results = self._contacts_port.Eval(context)
        apple, robot = self._apple, self._robot
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if (a == apple and b in robot) or (b == apple and a in robot):
                return True
        return False

    # ------------------------------------------------------------------ events
    def _update(self, context, discrete_state):
        p = self._params
        pressure = context.get_discrete_state(self._pressure_index).GetAtIndex(0)
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        book = context.get_discrete_state(self._book_index).value()
        t = context.get_time()
        gate = int(round(t / self._h)) % self._gate_every == 0
        quiet = not grasped and pressure == p.ambient_bar and book[_IN] == 0.0
        if quiet and book[_NEAR] == 0.0 and not gate:
            return  # far from the apple, nothing can change
        poses = self._poses_port.Eval(context)
        X_WL, p_WC, (h, _, near, far) = self._geometry(poses)
        new_book = book.copy()
        if gate:
            distance = segment_distance(poses[self._mount].translation(), X_WL.translation(), p_WC)
            new_book[_NEAR] = 1.0 if distance < self._near_distance else 0.0
            if quiet and new_book[_NEAR] == 0.0:
                discrete_state.get_mutable_vector(self._book_index).SetFromVector(new_book)
                return
        sealed = grasped or lip_seal(h, near, far, p.lip_reach, p.lip_tolerance)
        if sealed:
            goal, decay = p.vacuum_bar, self._decay_sealed
        else:
            goal, decay = p.ambient_bar, self._decay_leak
        pressure = goal + (pressure - goal) * decay
        if sealed:  # the bellows pumps: compressing (v < 0) pushes air out, extending draws it
            pressure = min(pressure * (1.0 - self._pump * self._bellows_port.Eval(context)[5]), p.ambient_bar)
        if pressure != p.ambient_bar and abs(pressure - p.ambient_bar) < 1e-12:
            pressure = p.ambient_bar  # back at ambient (lets the far test skip the update)
        discrete_state.get_mutable_vector(self._pressure_index).SetAtIndex(0, pressure)
        grasp_now = not grasped and pressure < p.grasp_threshold_bar
        if grasp_now:
            discrete_state.get_mutable_vector(self._grasped_index).SetAtIndex(0, 1.0)
        if not grasped:
            self._book_contacts(new_book, t, self._touching(context), grasp_now)
        discrete_state.get_mutable_vector(self._book_index).SetFromVector(new_book)

    def _book_contacts(self, book, t: float, touching: bool, grasp_now: bool) -> None:
        if touching:
            if book[_IN] == 0.0:
                book[_IN], book[_START] = 1.0, t
                book[_CONTACTS] += 1.0
            book[_LAST] = t
        ended = book[_IN] == 1.0 and not touching and t - book[_LAST] >= self._params.contact_debounce_s
        if ended or (grasp_now and book[_IN] == 1.0):
            duration = (t if grasp_now else book[_LAST]) - book[_START]
            book[_LONGEST] = max(book[_LONGEST], duration)
            book[_TOTAL] += duration
            book[_IN] = 0.0
            if not grasp_now:
                book[_BOUNCES] += 1.0

    # ------------------------------------------------------------------- calc
    def _sealed_now(self, context, grasped: bool):
        p = self._params
        X_WL, p_WC, (h, _, near, far) = self._geometry(self._poses_port.Eval(context))
        tolerance = 2.0 * p.lip_tolerance if grasped else p.lip_tolerance
        return lip_seal(h, near, far, p.lip_reach, tolerance), X_WL, p_WC

    def _calc_sealed(self, context, output):
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        output.SetAtIndex(0, 1.0 if grasped or self._sealed_now(context, False)[0] else 0.0)

    def _calc_forces(self, context, output):
        grasped = context.get_discrete_state(self._grasped_index).GetAtIndex(0) > 0.5
        pressure = context.get_discrete_state(self._pressure_index).GetAtIndex(0)
        if not grasped and pressure == self._params.ambient_bar:
            output.set_value(self._no_forces)  # no vacuum, no force: the common case
            return
        sealed, X_WL, p_WC = self._sealed_now(context, grasped)
        if not sealed:
            output.set_value(self._no_forces)
            return
        r = X_WL.translation() - p_WC
        f_W = (self._newton_per_bar * max(self._params.ambient_bar - pressure, 0.0) / np.sqrt(r @ r)) * r
        X_WB = self._poses_port.Eval(context)[self._mount]
        p_BL = X_WB.inverse() @ X_WL.translation()
        output.set_value([self._force(self._apple_index, self._p_AC, f_W), self._force(self._mount_index, p_BL, -f_W)])
