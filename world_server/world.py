"""The simulated world: pymunk physics, the robots' sensors and the neighbour radio.

One :class:`World` per run. The world loop drives it in the fixed tick order
act, physics, media, sense::

    world.step(commands)               # act + physics: dt in physics_substeps substeps
    inboxes = world.deliver(outboxes)  # media: the neighbour radio
    packets = world.sense(tick, inboxes)

Physics is top-down (no gravity), SI units. Robots are dynamic discs driven
the way pymunk's ``tank.py`` example drives its tank: each robot is tied to a
kinematic *control body* by a pivot joint and a gear joint with no error
correction (``max_bias = 0``) and a large ``max_force``; setting the control
body's velocity to the commanded differential-drive velocity makes the robot
follow it with a bounded force (:data:`ROBOT_DRIVE_FORCE`). The robot is
thus hard to push (the paper's guiders are not pushed aside by the objects)
yet is stopped by walls, obstacles and other robots. Drives are equal, so a
pusher ramming an object into a guider that holds still moves it a few
centimetres at the impact and then stalls against it. Objects are dynamic
discs that slide with ground friction (pivot and gear joints to the static
body, ``max_force`` from Coulomb friction, :data:`OBJECT_GROUND_MU`).

Chipmunk moves bodies before it solves their velocities, so a body moves
with the velocity of the previous substep: the first substep of a run only
sets the speed (0.1 m/s for 10 s covers 0.1 * (2000 - 1) * 5 ms).

Neighbour lists and radio inboxes are in id-string order (``G1``, ``G10``,
``G2``, ..., ``L``, ``P``): the contract's "id order".

Determinism: the only randomness is :attr:`World.rng`, seeded with the
scenario's seed, drawn in a fixed order (sensor noise in :meth:`World.sense`,
radio loss in :meth:`World.deliver`, each only when its fault is non-zero).
The physics step is fixed. Bodies and shapes are added in scenario order, so
the same scenario and commands give bit-identical poses in any process.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import NamedTuple

import numpy as np
import pymunk
import pymunk.batch as pmb

from robot_agent.interfaces import (
    METHOD_PRIORS,
    Message,
    Neighbour,
    ObjectSighting,
    Payload,
    Pose,
    SensePacket,
)
from world_server.priors import goal_bearings, object_sightings
from world_server.scenario import ROBOT_MASS, Scenario
from world_server.sensors import (
    TREE_FROM,
    RangeRing,
    close_pairs,
    cos_sin,
    range_and_bearing,
    static_segments,
    wrap_angle,
)

#: Standard gravity, m/s^2: the normal force of the objects' ground friction.
GRAVITY = 9.81
#: Ground (floor) friction coefficient of the objects, Coulomb. 0.3 is a paper
#: cup or light cardboard box on a smooth floor; the paper does not give one.
OBJECT_GROUND_MU = 0.3
#: The robot drive's force limit, N: the most the control joint may apply to
#: follow the commanded velocity. 2 kg * 50 m/s^2, so that the body tracks its
#: command within a substep (and an object of ~0.3 kg at 0.25 m/s, stopped in a
#: substep, needs only ~15 N to be held off), yet is finite so that a wall's
#: contact, which has no limit, always wins against it.
ROBOT_DRIVE_FORCE = 100.0
#: The robot drive's torque limit, N m: I * 500 rad/s^2 for the 2 kg, r = 0.1 m disc.
ROBOT_DRIVE_TORQUE = 5.0
#: Surface (Coulomb) friction of each shape; Chipmunk multiplies the two of a
#: contact, so every contact has mu = 0.25 (plastic on plastic or cardboard).
SURFACE_FRICTION = 0.5
#: Overlap, m, that Chipmunk leaves uncorrected between touching shapes. Its
#: default of 0.1 assumes pixels; half a millimetre is below anything a range
#: sensor here resolves, and keeps contacts from jittering.
COLLISION_SLOP = 5e-4
#: Collision solver iterations per substep. Chipmunk's default of 10 is enough
#: for the few simultaneous contacts of a formation at 10 substeps per tick.
SOLVER_ITERATIONS = 10

# Build the named tuples from a ready tuple, as their _make does, without the
# per-call attribute lookup (hundreds a tick).
_new_neighbour = partial(tuple.__new__, Neighbour)
_new_message = partial(tuple.__new__, Message)

# Collision types (pymunk shape.collision_type).
_ROBOT, _OBJECT, _OBSTACLE, _WALL = 1, 2, 3, 4

# Float layout of the batch reads: per body [angle, x, y, vx, vy, omega].
_STATE_FIELDS = (
    pmb.BodyFields.ANGLE
    | pmb.BodyFields.POSITION
    | pmb.BodyFields.VELOCITY
    | pmb.BodyFields.ANGULAR_VELOCITY
)
# The substep write: per body [vx, vy, omega].
_DRIVE_FIELDS = pmb.BodyFields.VELOCITY | pmb.BodyFields.ANGULAR_VELOCITY


class _BodyIO:
    """Reads and writes every body's state in one call each, with pymunk.batch.

    ``pymunk.batch.get_space_bodies`` builds its C argument block on every
    call, which costs as much as walking the bodies; the world does it twenty
    times a tick, so this builds the blocks once and calls the same C walkers.
    Those live in pymunk's private cffi module; if a pymunk lacks them it falls
    back to the public functions (same walkers, same results).
    """

    def __init__(self, space: pymunk.Space, read: pmb.Buffer, write: pmb.Buffer) -> None:
        self._space = space
        self._read = read
        self._write = write
        try:
            from pymunk._chipmunk_cffi import ffi, lib

            self._lib = lib
            self._get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
            self._set_fn = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
            self._get_data = ffi.new("pmBatchedData *")
            self._get_data.fields = _STATE_FIELDS.value
            self._get_data.floatArray = read._float_arr
            self._get_data.intArray = read._int_arr
            self._set_data = ffi.new("pmBatchedData *")
            self._set_data.fields = _DRIVE_FIELDS.value
            self._set_data.floatArray = write._float_arr
            self._set_data.intArray = write._int_arr
            self._cp_space = space._space
            self._read_arr = read._float_arr
            self._write_arr = write._float_arr
            self.fast = True
        except (ImportError, AttributeError):
            self.fast = False

    def get(self) -> None:
        """Fill the read buffer with [angle, x, y, vx, vy, omega] per body."""
        if self.fast:
            self._read_arr.num = 0
            self._lib.cpSpaceEachBody(self._cp_space, self._get_fn, self._get_data)
        else:
            self._read.clear()
            pmb.get_space_bodies(self._space, _STATE_FIELDS, self._read)

    def set(self) -> None:
        """Write [vx, vy, omega] per body from the write buffer."""
        if self.fast:
            arr = self._write_arr
            num = arr.num
            arr.num = 0  # the setter walks the array from its start
            self._lib.cpSpaceEachBody(self._cp_space, self._set_fn, self._set_data)
            arr.num = num
        else:
            pmb.set_space_bodies(self._space, _DRIVE_FIELDS, self._write)


class Readings(NamedTuple):
    """Every robot's sensors at one instant, robot order, as arrays."""

    xy: np.ndarray
    """(N, 2) m, map frame: only the leader's goes into its packet."""
    theta: np.ndarray
    """(N,) rad, in (-pi, pi]."""
    ranges: np.ndarray
    """(N, K) m, in ``[0, s_max]``, noise included."""
    neighbours: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """``observer, other, distance, bearing``, as from :func:`range_and_bearing`."""
    odo_v: np.ndarray
    """(N,) m/s along the heading."""
    odo_w: np.ndarray
    """(N,) rad/s."""


class World:
    """The simulated arena of one scenario. See the module docstring."""

    robot_ids: tuple[str, ...]
    """Robot ids in scenario order (leader, pusher, guiders)."""
    object_ids: tuple[str, ...]
    """Object ids in scenario order."""
    rng: np.random.Generator
    """The world's only source of randomness, seeded with ``scenario.seed``."""
    robot_obstacle_contacts: int
    """How many times a robot began touching an obstacle polygon, over the run."""
    robot_wall_contacts: int
    """How many times a robot began touching an arena wall, over the run."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.robot_ids = tuple(r.id for r in scenario.robots)
        self.object_ids = tuple(o.id for o in scenario.objects)
        self.rng = np.random.default_rng(scenario.seed)
        self.robot_obstacle_contacts = 0
        self.robot_wall_contacts = 0

        p = scenario.robot
        self._params = p
        self._n = len(scenario.robots)
        self._m = len(scenario.objects)
        self._dt = float(scenario.dt)
        self._substeps = int(scenario.physics_substeps)
        self._h = self._dt / self._substeps
        self._steps = 0
        priors = METHOD_PRIORS[scenario.method]
        # the pose is the path-planning leader's (a method that has one)
        posed = "leader_pose" in priors
        self._leader = tuple(posed and r.role == "leader" for r in scenario.robots)
        self._beacon = "goal_bearing" in priors
        self._sees_objects = "objects" in priors
        # Neighbours and radio messages are listed in id-string order (the
        # contract's "id order"); this is that order as robot indices.
        self._by_id = tuple(sorted(range(self._n), key=lambda i: self.robot_ids[i]))
        self._id_order = np.array(self._by_id, dtype=np.intp)
        self._id_rank = np.empty(self._n, dtype=np.intp)  # robot index -> place in id order
        self._id_rank[self._id_order] = np.arange(self._n)
        self._ids_arr = np.array(self.robot_ids, dtype=object)  # names by index, vectorised
        self._goal = np.asarray(scenario.goal, dtype=np.float64)
        self._object_r = np.array([o.radius for o in scenario.objects], dtype=np.float64)

        controls = self._build_space(scenario)
        space = self._space

        seg_start, seg_edge = static_segments(scenario.size, scenario.obstacles)
        self._ring = RangeRing(p.radius, p.sensing_range, p.sensor_angles, seg_start, seg_edge,
                               self._n, self._object_r)

        # The batch API walks the space's bodies in its own order: ours in
        # insertion order, then the static body. Check that once, here, so a
        # pymunk that walks differently fails loudly instead of driving the
        # wrong bodies.
        ours = controls + self._robot_bodies + self._object_bodies
        n, m = self._n, self._m
        self._n_bodies = len(ours)
        ids_buf = pmb.Buffer()
        pmb.get_space_bodies(space, pmb.BodyFields.BODY_ID, ids_buf)
        walked = list(memoryview(ids_buf.int_buf()).cast("P"))
        if walked[: self._n_bodies] != [b.id for b in ours]:
            raise RuntimeError("pymunk.batch walks bodies in an unexpected order")
        self._n_records = len(walked)
        self._robots = slice(n, 2 * n)  # rows of the state
        self._objects = slice(2 * n, 2 * n + m)
        self._circles = slice(n, 2 * n + m)  # robots then objects, as RangeRing.read wants
        # Batch buffers over numpy memory we own, so reading the state costs no
        # copy. pymunk keeps pointers to them: they are only written in place.
        # The read buffer has one spare record so that filling it to the last
        # record never makes pymunk grow (reallocate) it; __init__ checks that.
        self._read = np.zeros((self._n_records + 1) * 6, dtype=np.float64)
        self._read_buf = pmb.Buffer()
        self._read_buf.set_float_buf(self._read)
        self._rows = self._read[: self._n_records * 6].reshape(self._n_records, 6)
        # The substep write: [vx, vy, omega] for every body pymunk walks (the
        # static body's record stays zero).
        self._drive = np.zeros((self._n_records, 3), dtype=np.float64)
        self._drive_buf = pmb.Buffer()
        self._drive_buf.set_float_buf(self._drive.reshape(-1))
        self._io = _BodyIO(space, self._read_buf, self._drive_buf)
        self._applied = np.zeros((n, 2), dtype=np.float64)
        self._state_cache: np.ndarray | None = None
        rows = self._read_state()
        if not np.array_equal(rows[n : 2 * n, 1], [r.x for r in scenario.robots]):
            raise RuntimeError("pymunk.batch did not fill the read buffer in place")

    def _build_space(self, scenario: Scenario) -> list[pymunk.Body]:
        """The pymunk space of the scenario (:attr:`_space`): the robots' control
        bodies, the robots, the objects, then the obstacles and walls, in that
        order (the batch reads walk them so). Returns the control bodies."""
        p = scenario.robot
        space = pymunk.Space()
        space.iterations = SOLVER_ITERATIONS
        space.gravity = (0.0, 0.0)
        space.collision_slop = COLLISION_SLOP
        self._space = space
        static = space.static_body

        # Bodies go in as control bodies, robots, objects: pymunk.batch walks
        # them in that (insertion) order, and the control bodies' rows first
        # let one copy per substep cover all the dynamic bodies.
        robot_moment = pymunk.moment_for_circle(ROBOT_MASS, 0.0, p.radius)
        controls: list[pymunk.Body] = []
        self._robot_bodies: list[pymunk.Body] = []
        for spec in scenario.robots:
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = (spec.x, spec.y)
            control.angle = spec.theta
            space.add(control)
            controls.append(control)
        for spec, control in zip(scenario.robots, controls, strict=True):
            body = pymunk.Body(ROBOT_MASS, robot_moment)
            body.position = (spec.x, spec.y)
            body.angle = spec.theta
            shape = pymunk.Circle(body, p.radius)
            shape.friction = SURFACE_FRICTION
            shape.collision_type = _ROBOT
            pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
            pivot.max_bias = 0.0  # follow the velocity, never correct position
            pivot.max_force = ROBOT_DRIVE_FORCE
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = ROBOT_DRIVE_TORQUE
            space.add(body, shape, pivot, gear)
            self._robot_bodies.append(body)
        self._object_bodies: list[pymunk.Body] = []
        for o in scenario.objects:
            body = pymunk.Body(o.mass, pymunk.moment_for_circle(o.mass, 0.0, o.radius))
            body.position = (o.x, o.y)
            shape = pymunk.Circle(body, o.radius)
            shape.friction = SURFACE_FRICTION
            shape.collision_type = _OBJECT
            # Ground friction: the joints to the static body resist sliding with
            # the Coulomb force mu m g and turning with the torque of a disc of
            # uniform pressure, (2/3) mu m g R.
            slide = pymunk.PivotJoint(static, body, (0.0, 0.0), (0.0, 0.0))
            slide.max_bias = 0.0
            slide.max_force = OBJECT_GROUND_MU * o.mass * GRAVITY
            spin = pymunk.GearJoint(static, body, 0.0, 1.0)
            spin.max_bias = 0.0
            spin.max_force = 2.0 / 3.0 * OBJECT_GROUND_MU * o.mass * GRAVITY * o.radius
            space.add(body, shape, slide, spin)
            self._object_bodies.append(body)

        for poly in scenario.obstacles:
            block = pymunk.Poly(static, [(float(x), float(y)) for x, y in poly])
            block.friction = SURFACE_FRICTION
            block.collision_type = _OBSTACLE
            space.add(block)
        w, h = scenario.size
        corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        for i in range(4):
            wall = pymunk.Segment(static, corners[i], corners[(i + 1) % 4], 0.0)
            wall.friction = SURFACE_FRICTION
            wall.collision_type = _WALL
            space.add(wall)

        space.on_collision(_ROBOT, _OBSTACLE, begin=self._on_obstacle)
        space.on_collision(_ROBOT, _WALL, begin=self._on_wall)
        return controls

    # --- collision callbacks -------------------------------------------------

    def _on_obstacle(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.robot_obstacle_contacts += 1

    def _on_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.robot_wall_contacts += 1

    # --- state ---------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds: ``dt`` times the number of :meth:`step` calls so far
        (computed, not summed, so it does not drift)."""
        return self._steps * self._dt

    def _read_state(self) -> np.ndarray:
        """The live (B, 6) rows [angle, x, y, vx, vy, omega] per body: control
        bodies, robots, objects, then pymunk's static body. Overwritten by the
        next read."""
        self._io.get()
        return self._rows

    def _state(self) -> np.ndarray:
        """The state after the last step, read from pymunk once and cached."""
        if self._state_cache is None:
            self._state_cache = self._read_state().copy()
        return self._state_cache

    def _poses(self, rows: np.ndarray) -> np.ndarray:
        out = np.empty((rows.shape[0], 3))
        out[:, :2] = rows[:, 1:3]
        out[:, 2] = wrap_angle(rows[:, 0])
        return out

    def robot_poses(self) -> np.ndarray:
        """(N, 3) float64: x, y (m, map frame), theta (rad, in (-pi, pi]) per robot."""
        return self._poses(self._state()[self._robots])

    def object_poses(self) -> np.ndarray:
        """(M, 3) float64: x, y (m, map frame), theta (rad, in (-pi, pi]) per object."""
        return self._poses(self._state()[self._objects])

    def object_distances_to_goal(self) -> np.ndarray:
        """(M,) float64: distance from each object's centre to the goal point, m."""
        s = self._state()[self._objects]
        d: np.ndarray = np.hypot(s[:, 1] - self._goal[0], s[:, 2] - self._goal[1])
        return d

    def applied_commands(self) -> np.ndarray:
        """(N, 2) float64: the (v m/s, omega rad/s) actually applied in the last
        :meth:`step`, after the speed and acceleration limits."""
        return self._applied.copy()

    # --- act + physics ---------------------------------------------------------

    def step(self, commands: np.ndarray) -> None:
        """Advance ``dt`` seconds with the robots driving ``commands``.

        ``commands`` is (N, 2) float64, the desired (v m/s, omega rad/s) of
        each robot in robot order. Each is clamped to ``max_speed`` and
        ``max_turn_rate``, then moved from the previously applied command by at
        most ``max_accel * dt`` and ``max_turn_accel * dt`` (the bang-bang
        controller's limits), and held for the whole tick.
        """
        cmd = np.asarray(commands, dtype=np.float64)
        if cmd.shape != (self._n, 2):
            raise ValueError(f"commands must have shape ({self._n}, 2), got {cmd.shape}")
        if not np.isfinite(cmd).all():
            raise ValueError("commands must be finite")
        p = self._params
        v = np.clip(cmd[:, 0], -p.max_speed, p.max_speed)
        w = np.clip(cmd[:, 1], -p.max_turn_rate, p.max_turn_rate)
        prev = self._applied
        dv = p.max_accel * self._dt
        dw = p.max_turn_accel * self._dt
        v = prev[:, 0] + np.clip(v - prev[:, 0], -dv, dv)
        w = prev[:, 1] + np.clip(w - prev[:, 1], -dw, dw)
        self._applied = np.stack((v, w), axis=1)

        n = self._n
        rows = self._rows
        heading = rows[n : 2 * n, 0]
        dynamic = rows[n : self._n_bodies, 3:6]
        drive = self._drive
        drive_dynamic = drive[n : self._n_bodies]
        ctrl_vx = drive[:n, 0]
        ctrl_vy = drive[:n, 1]
        drive[:n, 2] = w
        space, io = self._space, self._io
        for _ in range(self._substeps):
            io.get()  # refreshes rows, so heading and dynamic
            # Dynamic bodies get their own velocities back unchanged; each control
            # body gets its robot's commanded speed along the robot's heading now.
            drive_dynamic[:] = dynamic
            ctrl_vx[:], ctrl_vy[:] = cos_sin(heading)
            ctrl_vx *= v
            ctrl_vy *= v
            io.set()
            space.step(self._h)
        self._steps += 1
        self._state_cache = None

    # --- sense -------------------------------------------------------------------

    def readings(self) -> Readings:
        """Every robot's sensors now, as arrays (see :class:`Readings`);
        :meth:`sense` makes the packets from them. Draws the range noise."""
        s = self._state()
        r = s[self._robots]
        xy = r[:, 1:3]
        theta = wrap_angle(r[:, 0])
        ranges = self._ring.read(s[self._circles, 1:3], theta)
        noise = self.scenario.faults.sensor_noise
        if noise > 0.0:
            ranges += self.rng.normal(0.0, noise, size=ranges.shape)
            np.clip(ranges, 0.0, self._params.sensing_range, out=ranges)
        neighbours = range_and_bearing(xy, theta, self._params.neighbour_range, self._id_order)
        ct, st = cos_sin(theta)
        return Readings(xy, theta, ranges, neighbours, r[:, 3] * ct + r[:, 4] * st, r[:, 5])

    def sense(self, tick: int, inboxes: Sequence[tuple[Message, ...]]) -> list[SensePacket]:
        """One :class:`SensePacket` per robot, in robot order, of the current state.

        ``inboxes[i]`` becomes robot ``i``'s ``inbox``. Range readings get
        Gaussian noise of std ``faults.sensor_noise`` (m), one (N, K) draw from
        :attr:`rng` per call when it is non-zero, clipped to ``[0, s_max]``.
        Only the leader gets ``pose``, and only in a method with a planning
        leader; the method's other priors (``goal_bearing``, ``objects``,
        :mod:`world_server.priors`) only in a method that has them.
        """
        if len(inboxes) != self._n:
            raise ValueError(f"need {self._n} inboxes, got {len(inboxes)}")
        n = self._n
        got = self.readings()
        if self._beacon or self._sees_objects:
            return self._sense_with_priors(tick, inboxes, got)
        xy = got.xy
        obs, other, dist, bearing = got.neighbours
        names = self._ids_arr[other].tolist()
        seen = list(map(_new_neighbour, zip(names, dist.tolist(), bearing.tolist(), strict=True)))
        ends = np.cumsum(np.bincount(obs, minlength=n)).tolist()
        odo_v = got.odo_v.tolist()
        odo_w = got.odo_w.tolist()
        theta_l = got.theta.tolist()
        ranges_l = got.ranges.tolist()
        t = self.time
        packets = []
        begin = 0
        for i in range(n):
            pose = Pose(float(xy[i, 0]), float(xy[i, 1]), theta_l[i]) if self._leader[i] else None
            # Positional, in field order (keywords cost a third more, 16 times a
            # tick); test_sensors pins every field's value.
            packets.append(
                SensePacket(
                    tick,
                    t,
                    tuple(ranges_l[i]),
                    tuple(seen[begin : ends[i]]),
                    theta_l[i],
                    odo_v[i],
                    odo_w[i],
                    tuple(inboxes[i]),
                    pose,
                )
            )
            begin = ends[i]
        return packets

    def _sense_with_priors(self, tick: int, inboxes: Sequence[tuple[Message, ...]],
                           got: Readings) -> list[SensePacket]:
        """:meth:`sense` for a method with priors: the same packets plus the
        goal beacon and the object sensor it has (see :mod:`world_server.priors`)."""
        n = self._n
        obs, other, dist, bearing = got.neighbours
        names = self._ids_arr[other].tolist()
        seen = list(map(_new_neighbour, zip(names, dist.tolist(), bearing.tolist(), strict=True)))
        ends = np.cumsum(np.bincount(obs, minlength=n)).tolist()
        beacon: list[float | None] = [None] * n
        if self._beacon:
            beacon = list(goal_bearings(got.xy, got.theta, self.scenario.goal))
        sights: list[tuple[ObjectSighting, ...] | None] = [None] * n
        if self._sees_objects:
            oxy = self._state()[self._objects, 1:3]
            sights = list(object_sightings(got.xy, got.theta, oxy, self.object_ids,
                                           self._params.neighbour_range))
        ranges_l = got.ranges.tolist()
        packets = []
        for i in range(n):
            begin = ends[i - 1] if i else 0
            pose = (Pose(float(got.xy[i, 0]), float(got.xy[i, 1]), float(got.theta[i]))
                    if self._leader[i] else None)
            packets.append(SensePacket(
                tick, self.time, tuple(ranges_l[i]), tuple(seen[begin : ends[i]]),
                float(got.theta[i]), float(got.odo_v[i]), float(got.odo_w[i]),
                tuple(inboxes[i]), pose, beacon[i], sights[i]))
        return packets

    # --- media ---------------------------------------------------------------------

    def _heard(self) -> list[list[int]]:
        """For each receiver, the other robots within ``comm_range`` of it, in id
        order: dense distances for a small team, a k-d tree's pairs for a crowd
        (the same exact test on the same differences, so the same lists)."""
        n = self._n
        xy = self._state()[self._robots, 1:3]
        reach = self._params.comm_range
        if n < TREE_FROM:
            dx = xy[None, :, 0] - xy[:, 0, None]
            dy = xy[None, :, 1] - xy[:, 1, None]
            within = (np.hypot(dx, dy) <= reach).tolist()
            return [[j for j in self._by_id if j != i and within[i][j]] for i in range(n)]
        rx, tx = close_pairs(xy, reach)
        near = np.hypot(xy[tx, 0] - xy[rx, 0], xy[tx, 1] - xy[rx, 1]) <= reach
        rx, tx = rx[near], tx[near]
        first = np.lexsort((self._id_rank[tx], rx))
        ends = np.cumsum(np.bincount(rx, minlength=n)).tolist()
        senders = tx[first].tolist()
        return [senders[b:e] for b, e in zip([0, *ends[:-1]], ends, strict=True)]

    def deliver(self, outboxes: Sequence[Sequence[Payload]]) -> list[tuple[Message, ...]]:
        """The neighbour radio: each robot's inbox for the next :meth:`sense`.

        ``outboxes[j]`` is what robot ``j`` (robot order) sent this tick.
        Receiver ``i`` gets every payload of every *other* robot whose centre
        is within ``comm_range`` of its own, senders in id-string order, each
        sender's payloads in outbox order. With ``faults.radio_loss`` > 0 each
        message is lost independently with that probability: one uniform draw
        from :attr:`rng` per candidate message, receivers in robot order, then
        senders and payloads in the order above. No draw when it is 0.
        """
        n = self._n
        if len(outboxes) != n:
            raise ValueError(f"need {n} outboxes, got {len(outboxes)}")
        if not any(outboxes):  # a silent tick: nothing to deliver, nothing to lose
            return [()] * n
        ids = self.robot_ids
        inboxes: list[list[Message]] = [[] for _ in range(n)]
        sent = [tuple(_new_message((ids[j], pl)) for pl in outboxes[j]) for j in range(n)]
        for i, heard in enumerate(self._heard()):
            box = inboxes[i]
            for j in heard:
                if sent[j]:
                    box.extend(sent[j])
        loss = self.scenario.faults.radio_loss
        if loss > 0.0:
            total = sum(len(b) for b in inboxes)
            keep = (self.rng.random(total) >= loss).tolist()
            k = 0
            for i, box in enumerate(inboxes):
                flags = keep[k : k + len(box)]
                inboxes[i] = [m for m, kept in zip(box, flags, strict=True) if kept]
                k += len(box)
        return [tuple(b) for b in inboxes]
