"""Every gain and threshold the controllers use, in one place.

Each entry of :data:`DEFAULTS` is ``name: (value, unit, source)``. A value
given in metres is either absolute or, where the name ends in ``_r``, a
multiple of the robot radius r (so the same table serves the 10 cm robots of
the paper's simulation and the 3.5 cm e-puck); ``_s`` multiples are of
``sensing_range`` (s_max). :func:`gains` resolves the table for one robot and
applies ``AgentConfig.gains`` overrides by name (the override is taken as the
raw table value, i.e. in the entry's own unit).

Sources: "eq. (n)" / "Table I" / "Alg. n" are the paper (Eoh 2022); "choice"
is ours where the paper is silent, with the reason; "measured" was tuned on
plotted runs of the built-in scenarios (see the controllers' docstrings).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from robot_agent.controllers.radio import KEEP_AGES
from robot_agent.interfaces import AgentConfig

#: name -> (value, unit, source and reason)
DEFAULTS: dict[str, tuple[float, str, str]] = {
    # --- shared ---------------------------------------------------------------
    "alpha": (0.5, "1", "eq. (3) curvature; 1/2 is the physical dipole, whose loops stay "
              "within ~0.1 m behind the line-up point, clear of the old head (measured)"),
    "detect_sigmas": (4.0, "range_noise", "choice: a range reading counts as something seen "
                      "only this many noise deviations below s_max; measured with 5 mm noise: "
                      "with none, a free ray read as seen half the time and the pusher drove "
                      "into a row at the start; at 3, 24 rays at 20 Hz still saw something "
                      "false every second or so (paper-one-obstacle 300-334 s over four seeds, "
                      "two layouts failed); at 4, 299 s and every layout succeeds"),
    "s_eps_r": (0.3, "r", "E3 of Table I, s_eps: a guider stops within 0.3 r (3 cm) of its "
                "reference point; tighter makes it circle, looser leaves ragged rows (measured)"),
    "advance_extra_r": (0.15, "r", "choice: the leader advances 2r + eps + this per cycle, so "
                        "the new head has room beside the old one (gap stays < any object)"),
    # --- guider, following-in-contact (Alg. 1) ----------------------------------
    "fic_speed": (1.0, "max_speed", "choice: forward speed while following in contact"),
    "fic_lost_speed": (0.45, "max_speed", "choice: speed on the arc when nothing is seen (Alg. 1 "
                       "first case), slower so the arc hugs a robot's back"),
    "s_desired_s": (0.45, "s_max", "Alg. 1 s_desired; 0.45 s_max keeps the follower's centre "
                    "2r + ~0.07 m from a row's centres: it cannot enter the 0.3 m corridor"),
    "fic_gain": (6.0, "rad/s per s_max", "choice: turn rate per unit of (side - s_desired)/s_max"),
    "fic_lost_radius_r": (2.6, "r", "choice: radius of the arc round a corner when contact is "
                          "lost (a robot's back: r + s_desired + r)"),
    "fic_front_block_s": (0.6, "s_max", "choice: a front reading below this turns the guider "
                          "in place away from its boundary"),
    "fic_free_block_s": (0.9, "s_max", "choice: a reading this close on the free side's front "
                         "diagonal (30..75 deg) also turns the guider away: gaps narrower "
                         "than ~2r + s_max (the corridor's mouth) are closed to followers"),
    "fic_horizon_s": (2.5, "s_max", "choice: the follower sees the robots that the "
                      "range-and-bearing board reports as discs up to this far (surface to "
                      "surface), so a row's gaps, a sparse ring's blind sectors and a dead "
                      "body never break its contact"),
    "fic_turn_rate": (0.7, "max_turn_rate", "choice: turn rate of the away-from-boundary turn"),
    "lane_tol_r": (0.8, "r", "choice: a lane waypoint counts as reached within this"),
    "lane_look_s": (1.0, "s_max", "choice: a heading is free when nothing the ring sees lies "
                    "in the robot's swept strip within this ahead"),
    "lane_margin_r": (0.3, "r", "choice: lateral margin of that strip beyond r"),
    "lane_contact": (3.0, "rad per s_max", "choice: bend of the lane heading per unit of "
                     "(side - s_desired)/s_max (Alg. 1's contact law)"),
    "lane_turn_gain": (3.0, "1/s", "choice: heading P gain of the lane follower"),
    "lane_stall": (20.0, "s", "choice: a follower that has come no nearer its waypoint for "
                   "this long squeezes: no margin beyond r, no contact bend"),
    # --- guider, lining-up (Alg. 2, eqs. (3)-(7)) ---------------------------------
    "line_speed": (0.9, "max_speed", "choice: cruise speed along the dipole field line"),
    "line_slow_dist_r": (1.5, "r", "choice: below this distance to the reference point the "
                         "speed ramps down linearly"),
    "line_c": (20.0, "1/m^2", "landing-curve constant c of the bang-bang steering, eq. (4)"),
    "line_direct_r": (0.5, "r", "choice: within this distance the guider aims straight at the "
                      "point (the field's direction is singular at the origin)"),
    # --- leader ---------------------------------------------------------------------
    "lead_speed": (1.0, "max_speed", "choice: moving-to-the-goal cruise speed"),
    "lead_min_speed": (0.1, "max_speed", "choice: creep speed at the end of the braking ramp"),
    "lead_brake": (0.5, "max_accel", "choice: deceleration of the braking ramp before a stop"),
    "lead_turn_gain": (2.5, "1/s", "choice: heading P gain of the path follower"),
    "lead_lookahead_r": (3.0, "r", "choice: pure-pursuit look-ahead on the planned path"),
    "lead_arrive_r": (0.3, "r", "choice: the leader has arrived within this of its final point"),
    "resync": (0.5, "advance", "choice: at E2L the leader creeps on while the other side's head "
               "would leave its slot within this fraction of a cycle's advance, so both rows "
               "cycle together again (a row gap grows by at most 0.5 x advance = 0.13 m: "
               "still below any object)"),
    "slot_free_r": (2.6, "r", "E1L/E2L: a slot counts as held by a robot while a guider's centre "
                    "is within 2r + eps + advance_extra of it (set in code from those)"),
    "side_sector_deg": (40.0, "deg", "E1L/E2L: side readings s_{+-pi/2} are the minimum over "
                        "rays within this of +-90 deg (a single ray misses robots in the gaps)"),
    "front_side_deg": (60.0, "deg", "Alg. 4 front-side reading s_{+-pi/3}"),
    "lineup_order_s": (1.0, "s_max", "Alg. 4 / E2G: order lining-up when the moving guider is "
                       "within 2r + this*s_max of the reference point"),
    "lead_wait_r": (2.5, "r", "choice (not in Table I): E1L also needs the pusher's "
                    "range-and-bearing reading within the object chain's length plus this, "
                    "so the leader never runs away from the objects"),
    "radio_keep": (0.85, "comm_range", "choice: with a side counted as guarded only because no "
                   "lane reaches it, the leader stops when no robot is within this fraction "
                   "of its radio range (it would lose the whole team)"),
    "dead_after": (2.0, "s", "Sec. V-B: a guider not heard of (gossip) for this long is excluded"),
    "dead_after_moving": (7.5, "s", "choice: the same for a guider the leader has sent along a "
                          "lane: round the back of the formation it is out of everyone's radio "
                          "reach for seconds (5.5 s seen); taken for dead, it was replaced, and "
                          "heard of again, two guiders went for one slot. Capped below the age "
                          "at which gossip tables drop an entry (radio.KEEP_AGES dead_after)"),
    "order_retry": (0.5, "s", "choice: a relay repeats an unacknowledged order this often"),
    "lane_clear_r": (0.25, "r", "choice: a route or approach lane is clear when it keeps r + "
                     "this from every obstacle and wall (map check)"),
    "approach_lane_r": (3.5, "r", "choice: length of the approach lane checked for phi"),
    "plan_clear_r": (0.5, "r", "planner: the path keeps max(r, largest object) + this from "
                     "obstacles (the corridor's half width when an obstacle is its wall)"),
    "plan_hug_r": (0.2, "r", "planner: a leg bent to run next to an obstacle keeps max(r + "
                   "eps, max(r, largest object) + this) from it: its face stands where the "
                   "row's inner edge would, so objects riding it do not jam on the first "
                   "guider past it (at plan_clear, 4 cm further out, they did)"),
    "plan_wall_r": (3.5, "r", "planner: keep this from the arena walls when possible (room "
                    "for a row and its followers), relaxed if no path exists"),
    "plan_grid_r": (0.5, "r", "planner: grid cell of a routed lane (planner.grid_route)"),
    # --- pusher (Alg. 3) ---------------------------------------------------------------
    "push_speed": (0.4, "max_speed", "choice: pushing speed; slower than the leader so the "
                   "objects stay packed, fast enough to keep up with the cycles"),
    "push_center_gain": (0.15, "rad/s per s_max", "Alg. 3 turning, as a P law on the "
                         "difference of the side readings (weak: a wall's gap reads as free; "
                         "measured: at 1.0 the e-puck pusher swerved to a row's gap while its "
                         "guider cycled and squeezed the ball out of the chain)"),
    "push_center_max": (0.3, "rad/s", "choice: the centring turn is clipped to this; "
                        "measured: 1.25 rad/s spun the pusher round at the box's corner"),
    "push_leader_gain": (1.5, "1/s", "choice: turn towards the leader's bearing (range and "
                         "bearing), which keeps the object chain in line"),
    "push_align_gain": (1.0, "1", "choice: K of the push-towards-the-leader law"),
    "push_flank_r": (5.0, "r", "E1P/E2P: a guider within this (centre to centre) on a side "
                     "flanks the pusher; 2 (2r + eps) covers the next guider after a tail leaves"),
    "push_pack_slack_r": (0.4, "r", "choice: the pusher holds when the leader is within the "
                          "object chain's length plus this (objects packed)"),
    "push_lean_deg": (5.0, "deg", "choice: while the pusher heads more than this off the "
                      "leader's bearing (the chain leans), Alg. 3's centring turn counts only "
                      "towards the leader (docs/history/2026-12-24-chain-lean.md)"),
    "push_turn_radius_r": (3.0, "r", "choice: with an object ahead the pusher turns on an arc "
                           "no tighter than this: pivoting against the chain pries the object "
                           "ahead out of it sideways"),
}


@dataclass(frozen=True, slots=True)
class Gains:
    """The resolved table for one robot (SI units)."""

    r: float
    s_max: float
    s_detect: float
    """A range reading at or above this is nothing seen (== s_max without noise)."""
    eps: float
    v_max: float
    w_max: float
    a_max: float
    al_max: float
    alpha: float
    s_eps: float
    advance: float
    fic_speed: float
    fic_lost_speed: float
    s_desired: float
    fic_gain: float
    fic_lost_radius: float
    fic_front_block: float
    fic_free_block: float
    fic_turn_rate: float
    fic_horizon: float
    lane_tol: float
    lane_look: float
    lane_margin: float
    lane_contact: float
    lane_turn_gain: float
    lane_stall_ticks: int
    line_speed: float
    line_slow_dist: float
    line_c: float
    line_direct: float
    lead_speed: float
    lead_min_speed: float
    lead_brake: float
    lead_turn_gain: float
    lead_lookahead: float
    lead_arrive: float
    lead_wait: float
    radio_keep: float
    slot_free: float
    resync: float
    side_sector: float
    front_side: float
    lineup_order: float
    dead_ticks: int
    dead_ticks_moving: int
    retry_ticks: int
    lane_clear: float
    approach_lane: float
    plan_clear: float
    plan_hug: float
    plan_wall: float
    plan_grid: float
    push_speed: float
    push_center_gain: float
    push_center_max: float
    push_leader_gain: float
    push_align_gain: float
    push_flank: float
    push_pack_slack: float
    push_lean: float
    push_turn_radius: float
    chain: float
    """Leader-to-pusher centre distance with the objects packed between them
    (eq. (1)), from the scenario's object radii."""
    object_max: float
    """The largest object's radius (0 without objects)."""


def raw(config: AgentConfig) -> dict[str, float]:
    """The table's values with ``config.gains`` overrides applied (unknown names refused)."""
    out = {k: v[0] for k, v in DEFAULTS.items()}
    over: Mapping[str, float] = config.gains or {}
    for k, v in over.items():
        if k not in out:
            raise KeyError(f"unknown gain {k!r}; known: {', '.join(sorted(out))}")
        out[k] = float(v)
    return out


def gains(config: AgentConfig) -> Gains:
    """Resolve the table for ``config``'s robot."""
    t = raw(config)
    p = config.robot
    r, s, v, w = p.radius, p.sensing_range, p.max_speed, p.max_turn_rate
    import math

    advance = 2 * r + p.margin + t["advance_extra_r"] * r
    dead_ticks = max(1, int(round(t["dead_after"] / config.dt)))
    return Gains(
        r=r, s_max=s, s_detect=max(0.5 * s, s - t["detect_sigmas"] * p.range_noise),
        eps=p.margin, v_max=v, w_max=w, a_max=p.max_accel,
        al_max=p.max_turn_accel,
        alpha=t["alpha"],
        s_eps=t["s_eps_r"] * r,
        advance=advance,
        fic_speed=t["fic_speed"] * v,
        fic_lost_speed=t["fic_lost_speed"] * v,
        s_desired=t["s_desired_s"] * s,
        fic_gain=t["fic_gain"] / s,
        fic_lost_radius=t["fic_lost_radius_r"] * r,
        fic_front_block=t["fic_front_block_s"] * s,
        fic_free_block=t["fic_free_block_s"] * s,
        fic_turn_rate=t["fic_turn_rate"] * w,
        fic_horizon=max(t["fic_horizon_s"] * s, s),
        lane_tol=t["lane_tol_r"] * r,
        lane_look=t["lane_look_s"] * s,
        lane_margin=t["lane_margin_r"] * r,
        lane_contact=t["lane_contact"],
        lane_turn_gain=t["lane_turn_gain"],
        lane_stall_ticks=max(1, int(round(t["lane_stall"] / config.dt))),
        line_speed=t["line_speed"] * v,
        line_slow_dist=t["line_slow_dist_r"] * r,
        line_c=t["line_c"],
        line_direct=t["line_direct_r"] * r,
        lead_speed=t["lead_speed"] * v,
        lead_min_speed=t["lead_min_speed"] * v,
        lead_brake=t["lead_brake"] * p.max_accel,
        lead_turn_gain=t["lead_turn_gain"],
        lead_lookahead=t["lead_lookahead_r"] * r,
        lead_arrive=t["lead_arrive_r"] * r,
        lead_wait=t["lead_wait_r"] * r,
        radio_keep=t["radio_keep"],
        slot_free=advance,
        resync=t["resync"],
        side_sector=math.radians(t["side_sector_deg"]),
        front_side=math.radians(t["front_side_deg"]),
        lineup_order=2 * r + t["lineup_order_s"] * s,
        dead_ticks=dead_ticks,
        dead_ticks_moving=max(1, min(KEEP_AGES * dead_ticks - 1,
                                     int(round(t["dead_after_moving"] / config.dt)))),
        retry_ticks=max(1, int(round(t["order_retry"] / config.dt))),
        lane_clear=t["lane_clear_r"] * r,
        approach_lane=t["approach_lane_r"] * r,
        plan_clear=t["plan_clear_r"] * r,
        plan_hug=t["plan_hug_r"] * r,
        plan_wall=t["plan_wall_r"] * r,
        plan_grid=t["plan_grid_r"] * r,
        push_speed=t["push_speed"] * v,
        push_center_gain=t["push_center_gain"] / s,
        push_center_max=t["push_center_max"],
        push_leader_gain=t["push_leader_gain"],
        push_align_gain=t["push_align_gain"],
        push_flank=t["push_flank_r"] * r,
        push_pack_slack=t["push_pack_slack_r"] * r,
        push_lean=math.radians(t["push_lean_deg"]),
        push_turn_radius=t["push_turn_radius_r"] * r,
        chain=2 * r + sum(2 * o for o in config.object_radii),
        object_max=max(config.object_radii, default=0.0),
    )
