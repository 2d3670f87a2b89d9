"""The phase machine of the paper's execution: measurement in, the next control period's targets out.

``ClosedLoop`` holds the host-side state of B rollouts (phase, phase start times, targets) and maps
each control instant's ``Measurement`` to the actuator targets of the next chunk of steps; the
phases and their set-points are described in ``scoopjax.sim.controller``, the plan-side geometry
(``Schedule``) is ``scoopjax.sim.schedule``'s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from scoopjax.sim.controller import PHASES, ControllerConfig
from scoopjax.sim.mjcf import PhysicsConfig
from scoopjax.sim.schedule import Schedule
from scoopjax.spatial import quat_matrix


def _min_jerk(r: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10 r³ − 15 r⁴ + 6 r⁵ of the clipped phase fraction r (0 → 1, zero velocity
    and acceleration at both ends: how an arm moves a held object)."""
    r = np.clip(r, 0.0, 1.0)
    return r * r * r * (10.0 + r * (-15.0 + 6.0 * r))


def object_center(obj_pos: np.ndarray, obj_quat: np.ndarray, center_local: np.ndarray) -> np.ndarray:
    """(B, 3) the object centre in the world (m), from the measured body pose.

    Args:
      obj_pos: (B, 3) object body position (m, world).
      obj_quat: (B, 4) object body orientation (w, x, y, z).
      center_local: (B, 3) the centre in the body frame (m; ``Schedule.center_local``).

    Example:
      >>> object_center(np.array([[0.1, 0.0, 0.02]]), np.array([[0.7071068, 0, 0, 0.7071068]]),
      ...               np.array([[0.01, 0.0, 0.0]])).round(3).tolist()  # body yawed by 90°: its x is world y
      [[0.1, 0.01, 0.02]]
    """
    return obj_pos + np.einsum("bij,bj->bi", quat_matrix(obj_quat), center_local)


def hinge_distance(hand_pos: np.ndarray, hand_quat: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(B,) measured D: x of the object centre in H (m), the distance from the hinge line.

    Args:
      hand_pos: (B, 3) position of H (the scoop frame) (m, world).
      hand_quat: (B, 4) orientation of H (w, x, y, z).
      center: (B, 3) the object centre (m, world; :func:`object_center`).

    Example:
      >>> hinge_distance(np.zeros((1, 3)), np.array([[0.7071068, 0, 0, 0.7071068]]),
      ...                np.array([[0.0, 0.2, 0.02]])).round(4).tolist()  # H yawed by 90°: its x axis is world y
      [0.2]
    """
    ex = np.ascontiguousarray(quat_matrix(hand_quat)[:, :, 0])  # H's x axis
    return np.einsum("bi,bi->b", ex, center - hand_pos)


@dataclasses.dataclass
class Measurement:
    """What the controller reads at a control instant, for B rollouts (SI; world frame unless said).

    Example:
      >>> B = 1
      >>> m = Measurement(q=np.zeros((B, 7)), wrist_force=np.zeros((B, 3)), obj_pos=np.zeros((B, 3)),
      ...                 obj_quat=np.tile([1.0, 0, 0, 0], (B, 1)), hand_pos=np.zeros((B, 3)),
      ...                 hand_quat=np.tile([1.0, 0, 0, 0], (B, 1)), f_scoop=np.zeros(B), palm_contact=np.zeros(B, bool))
      >>> m.q.shape
      (1, 7)
    """

    q: np.ndarray
    """(B, 7) the six wrist joints (P frame: m, m, m, rad, rad, rad) and the scoop hinge (rad)."""
    wrist_force: np.ndarray
    """(B, 3) the wrist force/torque sensor's force (N, palm frame)."""
    obj_pos: np.ndarray
    """(B, 3) object body position (m)."""
    obj_quat: np.ndarray
    """(B, 4) object body orientation (w, x, y, z)."""
    hand_pos: np.ndarray
    """(B, 3) position of H (the scoop frame) (m)."""
    hand_quat: np.ndarray
    """(B, 4) orientation of H."""
    f_scoop: np.ndarray
    """(B,) scoop motor torque (N m; positive closes)."""
    palm_contact: np.ndarray
    """(B,) the object touches the palm."""


class ClosedLoop:
    """The phase machine of B rollouts: ``controls`` maps a measurement to the next chunk's targets.

    Mutable host-side state (phase, phase start times, targets) lives here, one entry per
    rollout; everything is vectorised over the batch.

    Example:
      >>> from scoopjax.model.hand import HandParams
      >>> from scoopjax.sim import SimScene, controller, rollout
      >>> from scoopjax.sim.schedule import schedule
      >>> sc = SimScene.box()
      >>> plan = controller.as_plan(rollout.box_plan(sc))
      >>> cl = ClosedLoop([schedule(plan, sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())] * 2,
      ...                 PhysicsConfig(), ControllerConfig())  # two rollouts of one plan
      >>> cl.k, cl.phase.tolist(), cl.target.shape  # 2 ms steps per 20 ms control period; both settling
      (10, [0, 0], (2, 6))
    """

    def __init__(self, schedules: list[Schedule], physics: PhysicsConfig, cfg: ControllerConfig):
        self.cfg, self.mc = cfg, physics
        self.dt = physics.timestep
        self.k = max(int(round(cfg.control_period / self.dt)), 1)
        B = len(schedules)
        st = lambda f: np.stack([np.asarray(getattr(s, f), dtype=float) for s in schedules])
        self.wrist0, self.theta, self.x_a = st("wrist0"), st("theta"), st("x_a")
        self.up, self.move = st("up"), st("move")
        self.alpha, self.s, self.D_star, self.D0 = st("alpha"), st("slide_length"), st("D_star"), st("D0")
        self.c_local, self.z_touch = st("center_local"), st("z_touch")
        self.tendon_pre = physics.flex_stiffness * st("preclose_q")  # holds the pre-closed posture (free joints)
        self.k_tilt = 1.0 / np.log(self.D0 / self.D_star)
        self.phase = np.zeros(B, int)
        self.t0 = np.zeros(B)  # start time of the current phase
        self.start_step = np.zeros((B, len(PHASES) + 1), int)  # step at which each phase started (8: done)
        self.target = np.tile(self.wrist0, 1).copy()  # (B, 6) wrist targets
        self.tilt = np.zeros(B)
        self.tilt_end = np.zeros(B)  # tilt at the end of the slide
        self.closing = np.zeros(B)
        self.scoop_stopped = np.zeros(B, bool)
        self.tendon = np.zeros(B)
        self.f_ref = None  # wrist force at the end of the settle
        self.z_app0 = self.wrist0[:, 2].copy()
        self.lift0 = np.zeros((B, 3))
        self.slide_reached = np.zeros(B, bool)
        self.slide_start_c = np.full((B, 3), np.nan)  # object centre (world) at the start / end of the slide
        self.slide_end_c = np.full((B, 3), np.nan)
        self.touched = np.zeros(B, bool)
        self.D_end = np.full(B, np.nan)
        self.D_ref = np.zeros(B)
        self.travel_ref = np.zeros(B)
        self.slide_stalled = np.zeros(B, bool)
        self.slide_blocked = np.zeros(B, bool)
        self.f_scoop_prev = np.zeros(B)
        self.t_touch = np.full(B, np.nan)  # when the approach touched (or timed out)
        self.D_once = np.zeros(B)  # the one measurement of d before the slide (d_estimate "once")
        self.slide_x0 = np.zeros((B, 2))  # wrist target (x, y) at the start of the slide
        self.t_stop = np.zeros(B)  # when the scoop stopped closing

    def _enter(self, mask: np.ndarray, phase: int, t: float, step: int) -> None:
        self.phase[mask] = phase
        self.t0[mask] = t
        self.start_step[mask, phase] = step

    def controls(self, t: float, step: int, m: Measurement, active: np.ndarray) -> np.ndarray:
        """Update the phases from the measurement at time ``t`` and return the next control period's controls.

        Every rollout decides on the same grid (t = 0, T, 2T, … with T = ``control_period``)
        whatever the others of its batch do, as a real 50 Hz controller does; a timed phase ends at
        the first control instant at or after its duration. So a rollout's trajectory is the same
        alone or in any batch.

        Args:
          t: simulated time of the measurement (s).
          step: steps done so far.
          m: the measurement (rows of the active rollouts are used).
          active: (B,) rollouts still running.

        Returns:
          (B, k, nu) actuator targets for the next k = ``self.k`` steps (one control period), in
          ``ACTUATORS`` order.

        Example:
          >>> from scoopjax.model.hand import HandParams
          >>> from scoopjax.sim import SimScene
          >>> from scoopjax.sim.controller import as_plan
          >>> from scoopjax.sim.rollout import box_plan
          >>> from scoopjax.sim.schedule import schedule
          >>> sc = SimScene.box()
          >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
          >>> cl = ClosedLoop([sch], PhysicsConfig(), ControllerConfig())
          >>> m = Measurement(q=np.r_[sch.wrist0, 0.0][None], wrist_force=np.zeros((1, 3)), obj_pos=sc.object_pos[None],
          ...                 obj_quat=sc.object_quat[None], hand_pos=np.zeros((1, 3)), hand_quat=np.array([[1.0, 0, 0, 0]]),
          ...                 f_scoop=np.zeros(1), palm_contact=np.zeros(1, bool))
          >>> u = cl.controls(0.0, 0, m, np.ones(1, bool))
          >>> u.shape, bool(np.allclose(u[0, -1, :3], sch.wrist0[:3]))  # the settle holds the start pose
          ((1, 10, 10), True)
        """
        cfg, B = self.cfg, len(self.phase)
        ph = self.phase
        q = m.q
        cen = object_center(m.obj_pos, m.obj_quat, self.c_local)
        D = hinge_distance(m.hand_pos, m.hand_quat, cen)
        if self.f_ref is None:
            self.f_ref = m.wrist_force.copy()
        # Each phase's update runs only when a rollout is in that phase: with none, every masked
        # update below would change nothing (a batch of one spends most of its control time here).
        # settle -> approach
        e = active & (ph == 0) & (t >= cfg.t_settle - 1e-9)
        if e.any():
            self.f_ref[e] = m.wrist_force[e]
            self._enter(e, 1, t, step)
        # approach: descend until the wrist force reaches the threshold, then press t_press
        a = active & (ph == 1)
        if a.any():
            touch = a & ~self.touched & (np.linalg.norm(m.wrist_force - self.f_ref, axis=1) >= cfg.force_threshold)
            self.touched |= touch
            self.t_touch[touch] = t
            late = a & ~self.touched & (t - self.t0 >= cfg.t_approach_max - 1e-9)
            self.touched |= late
            self.t_touch[late] = t
            go = a & self.touched & (t - self.t_touch >= cfg.t_press - 1e-9)
            if go.any():
                self.slide_start_c[go] = cen[go]
                self.D_once[go] = D[go]  # the one measurement of d before the slide (d_estimate "once")
                self.slide_x0[go] = self.target[go, :2]
                self._enter(go, 2, t, step)
        # slide: ends at the measured D*, or after the travel limit
        sl = active & (ph == 2)
        if sl.any():
            D_real = D  # where the object really is (D below may be the estimate)
            travel = np.einsum("bi,bi->b", q[:, :2] - self.slide_x0, self.x_a[:, :2])  # measured hand travel
            once = cfg.d_estimate == "once"
            if once:  # d(t) = d0 − travel: the object is assumed to stay where it was seen
                D = np.where(sl, self.D_once - travel, D)
            reached = sl & (D <= self.D_star)
            start = sl & (self.t0 >= t - 1e-9)
            self.D_ref[start], self.travel_ref[start] = D[start], travel[start]
            win = sl & ~reached & (travel - self.travel_ref >= cfg.stall_travel - 1e-9)
            stall = win & (self.D_ref - D < cfg.stall_ratio * (travel - self.travel_ref)) & (not once)
            self.D_ref[win], self.travel_ref[win] = D[win], travel[win]
            limit = (t - self.t0) * cfg.slide_speed >= self.s + cfg.slide_overshoot - 1e-9  # the target's travel
            blocked = np.zeros(B, bool)
            if cfg.slide_force_limit > 0:
                blocked = sl & (t > self.t0 + 1e-9) & (np.abs(m.wrist_force[:, 0] - self.f_ref[:, 0]) >= cfg.slide_force_limit)
            self.slide_blocked[blocked & ~reached] = True
            over = sl & ~reached & (stall | limit | blocked)
            self.slide_stalled[stall & sl & ~reached] = True
            done = reached | over
            self.slide_reached[(reached & (D_real <= self.D_star + cfg.d_tolerance)) if once else reached] = True
            self.slide_end_c[done] = cen[done]
            self.D_end[done] = D_real[done]
            self.tilt_end[done] = self.tilt[done]
            self._enter(done, 3, t, step)
        # flex -> scoop
        f = active & (ph == 3) & (t - self.t0 >= cfg.t_flex - 1e-9)
        if f.any():
            self._enter(f, 4, t, step)
            self.target[f, 2] = q[f, 2]  # the scoop closes with the hand held in place, not pressed
        # scoop: stop on torque or palm contact or the closing limit; then hold
        sc = active & (ph == 4)
        if sc.any():
            rise = ((m.f_scoop - self.f_scoop_prev >= cfg.scoop_contact_rise) if cfg.scoop_contact_rise > 0
                    else np.zeros(B, bool))
            moving = self.closing > 0.05  # past the servo's start-up transient
            stop = sc & ~self.scoop_stopped & ((m.f_scoop >= cfg.scoop_stop_torque) | m.palm_contact | (rise & moving)
                                               | (self.closing >= cfg.scoop_close - 1e-9))
            self.scoop_stopped |= stop
            self.t_stop[stop] = t
            lift = sc & self.scoop_stopped & (t - self.t_stop >= cfg.t_scoop_hold - 1e-9)
            self.lift0[lift] = q[lift, :3]
            self._enter(lift, 5, t, step)
        self.f_scoop_prev = m.f_scoop.copy()
        for p_from, dur in ((5, cfg.t_lift), (6, cfg.t_move), (7, cfg.t_hold)):
            nxt = active & (ph == p_from) & (t - self.t0 >= dur - 1e-9)
            if nxt.any():
                self._enter(nxt, p_from + 1, t, step)

        # ---- targets for the next chunk (piecewise per step inside the chunk) ----
        k = self.k
        dt = self.dt
        tau = t + dt * (np.arange(k) + 1)  # (k,) times at the end of each step
        ctrl = np.zeros((B, k, 10))
        tgt = np.repeat(self.target[:, None, :], k, axis=1)  # (B, k, 6)
        ph = self.phase
        # Each phase's targets are computed on its own rows only (the same arithmetic per element
        # as on the whole batch; a phase with no rollout in it costs nothing).
        # approach (before touch): descend at approach_speed from the start height
        app = (ph == 1) & ~self.touched
        if app.any():
            tgt[app, :, 2] = self.z_app0[app, None] - cfg.approach_speed * np.clip(tau[None] - self.t0[app, None], 0, None)
        force_ctl = (ph >= 1) & (ph <= 3) & self.touched
        if force_ctl.any():
            tgt[force_ctl, :, 2] = (q[force_ctl, 2] - cfg.normal_force / self.mc.normal_kp)[:, None]
        # slide: velocity along x_a from the slide start; tilt integrates ω = k (v / D) α
        sl = ph == 2
        if sl.any():
            tgt[sl, :, :2] = (self.slide_x0[sl, None, :] + cfg.slide_speed * np.clip(tau[None] - self.t0[sl, None], 0, None)[..., None]
                              * self.x_a[sl, None, :2])
        D = np.maximum(D, self.D_star)
        omega = self.k_tilt * cfg.slide_speed / D * self.alpha  # ω = k (v / D) α, D measured at this instant
        tilt = self.tilt[:, None] + np.where(sl, omega, 0.0)[:, None] * (dt * (np.arange(k) + 1))[None]
        tilt = np.where(self.alpha[:, None] >= 0, np.minimum(tilt, self.alpha[:, None]), np.maximum(tilt, self.alpha[:, None]))
        # flex: tendon ramps up; the tilt completes to α
        fl = ph == 3
        tendon = np.repeat(self.tendon_pre[:, None], k, axis=1)  # pre-closed (or 0) until the flex
        tendon[ph >= 4] = cfg.tendon_force
        if fl.any():
            r_flex = np.clip((tau[None] - self.t0[fl, None]) / cfg.t_flex, 0.0, 1.0)
            tilt[fl] = self.tilt_end[fl, None] + (self.alpha[fl] - self.tilt_end[fl])[:, None] * r_flex
            pre = self.tendon_pre[fl, None]
            tendon[fl] = pre + (cfg.tendon_force - pre) * r_flex
        self.tilt = tilt[:, -1].copy()
        # scoop: the target closes at scoop_speed until stopped
        grow = (ph == 4) & ~self.scoop_stopped
        closing = self.closing[:, None] + np.where(grow[:, None], cfg.scoop_speed * dt * (np.arange(k) + 1)[None], 0.0)
        closing = np.minimum(closing, cfg.scoop_close)
        self.closing = closing[:, -1]
        # lift and move: from the measured wrist position at the lift's start (the press released)
        lifting = ph >= 5
        if lifting.any():
            pl = ph[lifting]
            t0 = self.t0[lifting, None]
            r_lift = np.where((pl == 5)[:, None], _min_jerk((tau[None] - t0) / cfg.t_lift), 1.0)
            r_move = np.where((pl == 6)[:, None], _min_jerk((tau[None] - t0) / cfg.t_move), (pl >= 7).astype(float)[:, None])
            tgt[lifting, :, :3] = (self.lift0[lifting, None, :] + cfg.lift_height * r_lift[..., None] * self.up[lifting, None, :]
                                   + r_move[..., None] * self.move[lifting, None, :])
        self.target = tgt[:, -1].copy()
        ctrl[:, :, 0:3] = tgt[:, :, :3]
        ctrl[:, :, 3] = self.wrist0[:, 3:4]
        ctrl[:, :, 4] = tilt
        ctrl[:, :, 5] = 0.0
        ctrl[:, :, 6:8] = self.theta[:, None, :]
        ctrl[:, :, 8] = tendon
        ctrl[:, :, 9] = tilt + closing
        return ctrl
