"""InfLqrController: the InfLQR baseline (Calinon et al.), everything online."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from drake_duallqr.control.dare import PoseInfiniteHorizonLqr
from drake_duallqr.control.timing import index_function
from drake_duallqr.learning.product_gmr import ProductGmr
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import compose_pose, pose_difference, relative_pose

__all__ = ["InfLqrController", "INF_FRAMES"]

#: Where InfLQR computes (the ``inf_frame`` convention): the paper's world, or the
#: authors' start frame S.
INF_FRAMES = ("world", "start")


class InfLqrController(LeafSystem):
    """At every control step: move each frame's marginal GMM to the world with the
    frames' current poses, multiply them per component (product of Gaussians), regress
    on the current time (GMR) and apply the infinite-horizon LQR gain of the DARE for
    ``Q_t = inv(Sigma_t)``: ``u = K_t (mu_t - x_t)``.

    The maths are two kernels, each tested against its reference:
    ``learning.product_gmr.ProductGmr`` (the frames' Gaussians in the world, their product
    and GMR at the current time) and ``control.dare.PoseInfiniteHorizonLqr`` (the
    closed-form DARE gain and the command). This system holds the ports, caches the
    reference for both outputs and outputs NaN when a pose is not finite.

    Conventions: ``transform`` (``"proper"`` or the authors' ``"mirrored"``: how each
    frame's Gaussians move), ``covariance`` (``"paper"`` or ``"moment_matched"`` GMR),
    ``time_index`` (``"step"`` or ``"authors"``) and ``frame`` (:data:`INF_FRAMES`):

    * ``"world"`` (the paper): the frames' poses, the product, the GMR, the DARE and
      ``u = K (mu - x_WE)`` are in world coordinates; ``u_W = u``.
    * ``"start"`` (the authors' ``timer_callback``): everything in the start frame S, the
      first frame. Each frame's marginal is moved by its exact pose in S
      (``x_SF = X_WS^-1 X_WF``, sxyz angles; S's own pose in S is the zero pose, their
      ``initial_pose``), the state is the tool's exact pose in S, ``x_SE``, and the next
      goal is ``x_SE + dt K (mu_S - x_SE)`` in S, taken to the world as
      ``X_WE_goal = X_WS X(x_SE_goal)``. ``u_W`` is the world pose rate that reaches that
      goal in one period, ``(x_WE_goal - x_WE) / dt`` (angles wrapped), so PoseCommand's
      ``x_WE + dt u_W`` is their goal; ``mu_W`` is ``X_WS X(mu_S)``.
      (``mu - x`` has its angles wrapped, as in the world; their code does not wrap,
      which differs only where the two differ by more than pi.)

    Input ports:
        x_WE (6): end-effector pose in the world.
        x_W<frame> (6) for each frame name: the frame poses in the world.
    Output ports:
        u_W (6): command in the world.
        mu_W (6): the regressed reference pose at this step, in the world (for logging).
    """

    def __init__(
        self,
        model: TPGMM,
        rate_hz: float,
        n_steps: int,
        rho: float,
        frame_names=("S", "T"),
        transform: str = "proper",
        covariance: str = "paper",
        time_index: str = "step",
        frame: str = "world",
    ):
        super().__init__()
        if len(frame_names) != model.n_frames:
            raise ValueError(f"{len(frame_names)} frame names for a model of {model.n_frames} frames")
        if frame not in INF_FRAMES:
            raise ValueError(f"InfLQR's frame must be one of {', '.join(INF_FRAMES)}, got {frame!r}")
        self._in_start = frame == "start"
        self._dt = 1.0 / float(rate_hz)
        # The kernels, public so that a step can be run without Drake (benchmarks).
        self.product_gmr = ProductGmr.from_model(model, transform, covariance)
        self._index = index_function(time_index)
        self.lqr = PoseInfiniteHorizonLqr(1.0 / float(rate_hz), rho)
        self._time = np.linspace(0.0, 100.0, n_steps)
        self._rate = float(rate_hz)
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._frames = [self.DeclareVectorInputPort(f"x_W{name}", 6) for name in frame_names]
        # The product + GMR depends on time and the frame poses only: compute it once per
        # step for both outputs.
        self._ref = self.DeclareCacheEntry(
            description="reference",
            value_producer=ValueProducer(allocate=AbstractValue.Make(_Reference()).Clone, calc=self._calc_reference),
            prerequisites_of_calc={self.time_ticket()} | {self.input_port_ticket(p.get_index()) for p in self._frames},
        )
        self._u_W = self.DeclareVectorOutputPort("u_W", 6, self._calc_u)
        self._mu_W = self.DeclareVectorOutputPort("mu_W", 6, self._calc_mu)

    # ------------------------------------------------------------------ ports

    def get_x_WE_input_port(self):
        return self._x_WE

    def get_x_WF_input_port(self, j):
        """The input ``x_W<frame_names[j]>``: frame j's pose."""
        return self._frames[j]

    def get_u_W_output_port(self):
        return self._u_W

    def get_mu_W_output_port(self):
        return self._mu_W

    @property
    def time_axis(self):
        """The GMR time of each control step (n_steps,), percent of the task."""
        return self._time

    def reference(self, context):
        """(mu (6,), sigma (6, 6)) of the product GMM regressed at this step, in the
        coordinates the controller computes in (the world, or S for ``frame="start"``)."""
        r = self._ref.Eval(context)
        return r.mu, r.sigma

    def frame_poses(self, x_WF):
        """The poses (J, 6) the frames' marginals are moved by: ``x_WF`` itself in the
        world; in S, S's zero pose and every other frame's exact pose in S."""
        if not self._in_start:
            return x_WF
        x_WS = x_WF[0]
        return [np.zeros(6)] + [relative_pose(x_WS, x) for x in x_WF[1:]]

    def goal(self, mu, sigma, x_WE, x_WS):
        """``(x_WE_goal, u)``, the next goal in the world and the command in the
        controller's coordinates, from the reference ``(mu, sigma)`` (:meth:`reference`),
        the tool pose ``x_WE`` and (used for ``frame="start"``) the start frame's ``x_WS``."""
        if not self._in_start:
            u = self.lqr.control(mu, sigma, x_WE)
            return x_WE + self._dt * u, u
        x_SE = relative_pose(x_WS, x_WE)
        u = self.lqr.control(mu, sigma, x_SE)
        return compose_pose(x_WS, x_SE + self._dt * u), u

    def _calc_reference(self, context, value):
        ref = value.get_mutable_value()
        k = self._index(context.get_time(), self._rate, self._time.size)
        x_WF = [p.Eval(context) for p in self._frames]
        ref.x_WS = x_WF[0]
        if not all(np.all(np.isfinite(x)) for x in x_WF):  # a NaN frame pose: no reference
            ref.mu, ref.sigma = np.full(6, np.nan), np.full((6, 6), np.nan)
            return
        ref.mu, ref.sigma = self.product_gmr.regress(self._time[k], self.frame_poses(x_WF))

    def _calc_u(self, context, output: BasicVector):
        r = self._ref.Eval(context)
        x = self._x_WE.Eval(context)
        if not (np.all(np.isfinite(r.mu)) and np.all(np.isfinite(x))):
            output.set_value(np.full(6, np.nan))  # PoseCommand holds the last pose
            return
        if not self._in_start:
            output.set_value(self.lqr.control(r.mu, r.sigma, x))
            return
        x_WE_goal, _ = self.goal(r.mu, r.sigma, x, r.x_WS)
        output.set_value(pose_difference(x_WE_goal, x) / self._dt)

    def _calc_mu(self, context, output: BasicVector):
        r = self._ref.Eval(context)
        output.set_value(compose_pose(r.x_WS, r.mu) if self._in_start and np.all(np.isfinite(r.mu)) else r.mu)


class _Reference:
    __slots__ = ("mu", "sigma", "x_WS")

    def __init__(self):
        self.mu = np.zeros(6)
        self.sigma = np.eye(6)
        self.x_WS = np.zeros(6)
