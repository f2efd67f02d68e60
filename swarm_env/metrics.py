"""Episode metrics, accumulated batched over E worlds from the env's per-step quantities.

| metric                  | definition                                                                  |
|-------------------------|-----------------------------------------------------------------------------|
| inside_fraction         | fraction of robots inside the target now (at episode end: the final one)    |
| inside_fraction_tail    | mean inside fraction over the last ``tail_seconds`` (50 s) of the episode    |
|                         | (the reproduction's measure, docs/model.md section 8), or the episode so far |
| all_inside_time         | first time (s) every robot was inside at once, or None                      |
| converged               | all inside and slower than the threshold for the settling time (episode end) |
| min_separation          | smallest distance (m) between two robots of the world over the episode      |
| collisions              | number of collision onsets: a pair closer than the collision distance that  |
|                         | was not at the previous step                                                |
| obstacle_contacts       | number of contact onsets of a robot with an obstacle or wall                |
| contact_time            | robot-seconds in contact with another robot (centre distance <= 2 r (1 +   |
|                         | ``contacts.CONTACT_TOLERANCE``): resting contact as the solver holds it     |
|                         | counts), summed over robots and divided by N (s per robot)                  |
| obstacle_contact_time   | the same for contact with an obstacle or wall (s per robot)                 |
| max_robot_penetration   | largest robot-robot overlap 2 body_radius - d seen in the episode (m, 0 if  |
|                         | none)                                                                       |
| max_obstacle_penetration| largest depth of a body into an obstacle or wall seen in the episode (m)    |
| collided_fraction       | fraction of robots that ever touched another robot                          |
| contact_onsets          | robot-robot contact onsets with hysteresis: a pair's contact begins at      |
|                         | d < 2 r and ends only above 2 r (1 + ``contacts.CONTACT_TOLERANCE``)       |
| obstacle_contact_onsets | the same for a body and an obstacle or wall (depth > 0 begins, below        |
|                         | -2 r ``CONTACT_TOLERANCE`` ends)                                             |
| uniformity              | coefficient of variation (std / mean) of the nearest-neighbour distances of |
|                         | the robots inside the shape now (None with fewer than two inside; lower is  |
|                         | more even)                                                                  |
| coverage                | fraction of the shape's area within the sensing radius of some robot, now  |
|                         | (``swarm_env.formation_quality``; docs/model.md "Formation quality")        |
| shape_error             | mean of the two directed mean nearest-point distances between the robots   |
|                         | and the filled shape, now (m)                                               |
| connectivity            | fraction of the sampled times (every second of the episode, t = 0          |
|                         | included) at which the disk graph at the sensing radius is connected       |
|                         | (lambda_2 > 0); None above ``QUALITY_MAX_ROBOTS`` robots                    |
| min_lambda2             | the smallest lambda_2 (algebraic connectivity) at those times; None above  |
|                         | ``QUALITY_MAX_ROBOTS`` robots                                               |
| convergence_time        | first time (s) after which inside_fraction stayed at or above              |
|                         | ``CONVERGENCE_THRESHOLD`` (0.95) to the end of the episode, or None        |
| mean_path_length        | mean over robots of the distance travelled (m)                              |
| control_effort          | mean over robots and steps of ||u_i|| / (m a_max), in [0, 1]                |
| time                    | episode time (s)                                                            |

With robots that fail or join, or worlds smaller than N (``swarm_env.membership``), every
fraction and mean counts the *alive* robots only: inside_fraction is the alive robots inside
over the alive robots, all_inside_time the first time every alive robot was inside, the
contact times and the control effort are per alive robot, mean_path_length and
collided_fraction are over the robots alive at some time of the episode. The pair metrics
(min_separation, collisions, contacts) are over the bodies in the world: a robot that failed
and stopped is still a body another robot can hit; a removed or absent one is none. A world
with no robot alive never divides by zero: its fractions are 0.

With the safety filter on (``safety_filter=True``, ``swarm_env.safety``), three more:

| metric                    | definition                                                                |
|---------------------------|---------------------------------------------------------------------------|
| filter_intervention_rate  | fraction of robot-steps whose force the filter changed                    |
| filter_mean_correction    | mean over robot-steps of ||u' - u|| / (m a_max) (u the limited force, u'   |
|                           | the filtered one; 0 where unchanged)                                      |
| filter_infeasible_rate    | fraction of robot-steps with no force within the actuator limit meeting    |
|                           | the barrier conditions (the least-violating force was applied)            |

Pairs come from the step's ``neighbours.PairView`` (``StepView.pairs``): collisions as sorted
pair keys, the minimum separation per world, the nearest-neighbour distances for uniformity;
its dense and cell-list paths give the same numbers.
"""

from __future__ import annotations

import numpy as np

from swarm_env import formation_quality as quality
from swarm_env.neighbours import PairView
from swarm_env.safety import FILTER_METRICS, FilterStats
from swarm_env.step import StepView

__all__ = [
    "contact_onsets",
    "MetricsTracker",
    "METRIC_NAMES",
    "METRIC_UNITS",
    "CONTACT_METRICS",
    "QUALITY_METRICS",
    "FILTER_METRICS",
    "CONVERGENCE_THRESHOLD",
    "QUALITY_MAX_ROBOTS",
    "formation_quality",
]

formation_quality = quality.formation_quality

#: convergence_time: the inside fraction the swarm must keep to the end of the episode
CONVERGENCE_THRESHOLD = 0.95

#: most robots for which the tracker samples connectivity during the episode (a dense N x N
#: eigenproblem once per simulated second); above it connectivity and min_lambda2 are None
QUALITY_MAX_ROBOTS = 256

#: the formation quality metrics (issue 34): how well the shape is filled, not only entered
QUALITY_METRICS = ("coverage", "shape_error", "connectivity", "min_lambda2", "convergence_time")

#: the contact (safety) metrics: onsets, contact times, depths and the share of robots that
#: touched; the one list of their names (FormationBench's ``SAFETY_KEYS`` derive from it)
CONTACT_METRICS = (
    "collisions",
    "obstacle_contacts",
    "contact_time",
    "obstacle_contact_time",
    "max_robot_penetration",
    "max_obstacle_penetration",
    "collided_fraction",
)

METRIC_NAMES = (
    "inside_fraction",
    "inside_fraction_tail",
    "all_inside_time",
    "converged",
    "min_separation",
    *CONTACT_METRICS,
    "contact_onsets",
    "obstacle_contact_onsets",
    "uniformity",
    *QUALITY_METRICS,
    "mean_path_length",
    "control_effort",
    "time",
)

#: the unit of each metric, for tables ("0-1": a fraction; "onsets": contact onsets per episode)
METRIC_UNITS = {
    "inside_fraction": "0-1",
    "inside_fraction_tail": "0-1",
    "all_inside_time": "s",
    "converged": "0-1",
    "min_separation": "m",
    "collisions": "onsets",
    "obstacle_contacts": "onsets",
    "contact_time": "s",
    "obstacle_contact_time": "s",
    "max_robot_penetration": "m",
    "max_obstacle_penetration": "m",
    "collided_fraction": "0-1",
    "contact_onsets": "onsets",
    "obstacle_contact_onsets": "onsets",
    "uniformity": "std/mean",
    "coverage": "0-1",
    "shape_error": "m",
    "connectivity": "0-1",
    "min_lambda2": "lambda_2",
    "convergence_time": "s",
    "mean_path_length": "m",
    "control_effort": "m a_max",
    "time": "s",
    "mean_return": "reward",
    "filter_intervention_rate": "0-1",
    "filter_mean_correction": "m a_max",
    "filter_infeasible_rate": "0-1",
}


def contact_onsets(world, sel=slice(None)) -> dict[str, np.ndarray]:
    """The keyword arguments of ``MetricsTracker.observe_contacts`` for the onsets with
    hysteresis, from a ``World``'s contact state (``contact_keys``, ``contact_distance``,
    ``obstacle_depth``) of the worlds ``sel``; the thresholds are ``contacts.TOUCH_SLOP``
    (begins) and ``contacts.CONTACT_TOLERANCE`` (ends)."""
    from swarm_env.contacts import CONTACT_TOLERANCE, TOUCH_SLOP

    r = world.config.robot.body_radius
    return {
        "contact_keys": world.contact_keys,
        "contact_begins": world.contact_distance < 2.0 * r * (1.0 + TOUCH_SLOP),
        "obstacle_band": world.obstacle_depth[sel] > -2.0 * r * CONTACT_TOLERANCE,
    }


class MetricsTracker:
    """Running episode metrics for E worlds of N robots, read from the step's ``StepView``
    (its ``pairs``, ``neighbours.PairView``, give the collisions, the minimum separation and
    the nearest-neighbour distances the same way at every N; no (E, N, N) array is held)."""

    def __init__(
        self,
        num_worlds: int,
        num_robots: int,
        horizon: float,
        tail_seconds: float = 50.0,
        dt: float = 0.05,
        sensing_radius: float | None = None,
        filter_metrics: bool = False,
    ):
        """``sensing_radius`` (m): the disk graph's edge and coverage's reach of the formation
        quality metrics; None leaves those metrics None. ``filter_metrics``: report the safety
        filter's ``FILTER_METRICS`` (``observe_filter``)."""
        self.E, self.N = num_worlds, num_robots
        self.sensing_radius = sensing_radius
        self._quality_stride = max(1, int(round(1.0 / dt)))  # connectivity: once a simulated second
        self._track_connectivity = sensing_radius is not None and num_robots <= QUALITY_MAX_ROBOTS
        self.horizon, self.tail_seconds = horizon, tail_seconds
        # the last tail_seconds of inside fractions, so that an episode ended early by
        # convergence still reports its own last 50 s
        self._window = int(np.ceil(tail_seconds / dt)) + 2
        E, N = num_worlds, num_robots
        self._steps = np.zeros(E, dtype=np.int64)
        self._ring_frac = np.zeros((E, self._window))
        self._ring_time = np.full((E, self._window), -np.inf)
        self._all_inside_time = np.full(E, np.nan)
        self._min_sep = np.full(E, np.inf)
        self._collisions = np.zeros(E, dtype=np.int64)
        self._contacts = np.zeros(E, dtype=np.int64)
        self._path = np.zeros((E, N))
        self._effort = np.zeros(E)
        self._prev_keys = np.zeros(0, dtype=np.int64)  # colliding pairs, sorted keys (e N + i) N + j, i < j
        self._pairs: PairView | None = None  # the last step's pairs (uniformity in ``summary``)
        self._prev_contact = np.zeros((E, N), dtype=bool)
        self._inside_now = np.zeros(E)
        self._inside = np.zeros((E, N), dtype=bool)
        self._converged = np.zeros(E, dtype=bool)
        self._time = np.zeros(E)
        self._contact_acc = _ContactAccumulator(E, N)  # the harm metrics (issue 17)
        self._alive = np.ones((E, N), dtype=bool)  # who acts now (swarm_env.membership)
        self._ever_alive = np.ones((E, N), dtype=bool)
        # the safety filter's robot-step counts (``FILTER_METRICS``), reported when it is on
        self.filter_metrics = bool(filter_metrics)
        self._filter = np.zeros((E, 4))  # robot-steps, changed, correction sum, infeasible
        self._positions: np.ndarray | None = None  # the last view's (E, N, 2), for the quality metrics
        self._contour: np.ndarray | None = None  # the last view's (E, K, 2) target contour
        self._conn_samples = np.zeros(E, dtype=np.int64)
        self._conn_connected = np.zeros(E, dtype=np.int64)
        self._min_lambda2 = np.full(E, np.inf)
        self._converged_since = np.full(E, np.nan)  # start of the current run at >= the threshold

    def reset(self, worlds: np.ndarray) -> None:
        """Zero the accumulators of the given worlds."""
        w = np.asarray(worlds)
        self._contact_acc.reset(w)
        self._own_held()
        for arr, value in (
            (self._steps, 0),
            (self._ring_frac, 0.0),
            (self._ring_time, -np.inf),
            (self._all_inside_time, np.nan),
            (self._min_sep, np.inf),
            (self._collisions, 0),
            (self._contacts, 0),
            (self._path, 0.0),
            (self._effort, 0.0),
            (self._prev_contact, False),
            (self._inside_now, 0.0),
            (self._inside, False),
            (self._converged, False),
            (self._time, 0.0),
            (self._ever_alive, False),
            (self._filter, 0.0),
            (self._conn_samples, 0),
            (self._conn_connected, 0),
            (self._min_lambda2, np.inf),
            (self._converged_since, np.nan),
        ):
            arr[w] = value
        self._prev_keys = self._prev_keys[~np.isin(self._prev_keys // (self.N * self.N), w)]

    def _own_held(self) -> None:
        """Copy the arrays ``update`` keeps by reference before writing into them in place."""
        self._prev_contact = self._prev_contact.copy()
        self._inside = self._inside.copy()
        self._alive = self._alive.copy()

    def _check(self, view: StepView) -> None:
        if view.inside.shape != (self.E, self.N):
            raise ValueError(
                f"the step view holds {view.inside.shape} robots, the tracker {(self.E, self.N)}"
            )

    def observe_start(self, worlds: np.ndarray, view: StepView) -> None:
        """Record the state right after reset of the given worlds (``view``: the state of all
        worlds); contacts present at t = 0 are not onsets."""
        w = np.asarray(worlds)
        self._check(view)
        self._own_held()
        pairs = view.pairs
        alive = view.alive_mask
        self._alive[w] = alive[w]
        self._ever_alive[w] |= alive[w]
        self._inside_now[w] = np.count_nonzero(view.inside[w], axis=-1) / _count(alive[w])
        self._min_sep[w] = pairs.min_separation[w]
        keys = pairs.collision_keys
        mine = np.isin(keys // (self.N * self.N), w)
        self._prev_keys = np.union1d(
            self._prev_keys[~np.isin(self._prev_keys // (self.N * self.N), w)], keys[mine]
        )
        self._pairs = pairs  # the other worlds' pairs are unchanged since their last step
        self._prev_contact[w] = view.obstacle_contact[w]
        self._inside[w] = view.inside[w]
        self._keep_shape(view)
        self._sample_connectivity(view, w)
        start = self._inside_now[w] >= CONVERGENCE_THRESHOLD
        self._converged_since[w] = np.where(start, 0.0, np.nan)

    def _keep_shape(self, view: StepView) -> None:
        self._positions, self._contour = view.positions, view.contour_vertices

    def _sample_connectivity(self, view: StepView, worlds: np.ndarray) -> None:
        """lambda_2 of the disk graph of ``worlds`` now (connectivity, min_lambda2)."""
        if not self._track_connectivity or len(worlds) == 0:
            return
        assert self.sensing_radius is not None
        mask = None if view.alive is None else view.alive[worlds]  # the alive robots' graph
        lam2 = quality.algebraic_connectivity(view.positions[worlds], self.sensing_radius, mask)
        self._conn_samples[worlds] += 1
        self._conn_connected[worlds] += lam2 > quality.CONNECTIVITY_TOLERANCE
        self._min_lambda2[worlds] = np.minimum(self._min_lambda2[worlds], lam2)

    def update(
        self,
        view: StepView,
        displacement: np.ndarray,
        applied_force: np.ndarray,
        max_force: float,
        converged: np.ndarray,
    ) -> None:
        """Accumulate one step for all worlds: ``view`` the state after it, ``displacement``
        and ``applied_force`` (E, N, 2) (after the actuator limit, of norm <= ``max_force``),
        ``converged`` (E,). The tracker keeps references to the view's arrays (for the next
        step's onsets and for ``summary``)."""
        self._check(view)
        time, inside, pairs = view.time, view.inside, view.pairs
        alive = view.alive_mask
        acted = _count(self._alive)  # the robots that acted in this step (alive before it)
        self._alive = alive
        self._ever_alive |= alive
        count = _count(alive)
        frac = np.count_nonzero(inside, axis=-1) / count
        self._steps += 1
        self._time = time.copy()
        self._inside_now = frac
        slot = (self._steps - 1) % self._window
        rows = np.arange(self.E)
        self._ring_frac[rows, slot] = frac
        self._ring_time[rows, slot] = time
        all_in = (inside | ~alive).all(axis=-1) & alive.any(axis=-1)
        if all_in.any():
            first = np.isnan(self._all_inside_time) & all_in
            self._all_inside_time[first] = time[first]
        np.minimum(self._min_sep, pairs.min_separation, out=self._min_sep)
        keys = pairs.collision_keys
        new = keys[~np.isin(keys, self._prev_keys, assume_unique=True)]
        if len(new):
            self._collisions += np.bincount(new // (self.N * self.N), minlength=self.E)
        self._prev_keys = keys
        self._pairs = pairs
        contact = view.obstacle_contact
        if contact.any():
            self._contacts += np.count_nonzero(contact & ~self._prev_contact, axis=-1)
        self._prev_contact = contact
        sq = displacement * displacement
        self._path += np.sqrt(sq[..., 0] + sq[..., 1])
        sq = applied_force * applied_force
        self._effort += np.sqrt(sq[..., 0] + sq[..., 1]).sum(axis=-1) / (acted * max_force)
        # uniformity depends on the current state only: keep it, compute it in ``summary``
        self._inside = inside
        self._converged |= converged
        self._keep_shape(view)
        if self._track_connectivity:
            self._sample_connectivity(view, np.flatnonzero(self._steps % self._quality_stride == 0))
        above = frac >= CONVERGENCE_THRESHOLD - 1e-12
        self._converged_since = np.where(
            above, np.where(np.isnan(self._converged_since), time, self._converged_since), np.nan
        )

    def observe_contacts(
        self,
        *,
        touching: np.ndarray,
        obstacle_touching: np.ndarray,
        robot_penetration: np.ndarray,
        obstacle_penetration: np.ndarray,
        dt: float,
        worlds: np.ndarray | None = None,
        contact_keys: np.ndarray | None = None,
        contact_begins: np.ndarray | None = None,
        obstacle_band: np.ndarray | None = None,
    ) -> None:
        """Accumulate the contact metrics of one step (``dt`` > 0) or of the start state
        (``dt`` = 0, after ``reset``: penetrations and who touches, no time): touching and
        obstacle_touching (W, N) bool (within the contact band), the penetrations (W,) m, of
        ``worlds`` (default all). With ``contact_keys`` (the sorted pairs within the band, of all
        worlds) and ``contact_begins`` (bool per key: closer than 2 r), ``obstacle_band``
        (W, N, within the band of a wall): the onsets with hysteresis (``contact_onsets``, ``obstacle_contact_onsets``)."""
        w = np.arange(self.E) if worlds is None else np.asarray(worlds)
        alive = self._alive[w]
        self._contact_acc.observe(
            w, touching & alive, obstacle_touching & alive, robot_penetration, obstacle_penetration, dt, alive
        )
        if contact_keys is not None:
            begins = np.ones(len(contact_keys), dtype=bool) if contact_begins is None else contact_begins
            band = obstacle_touching if obstacle_band is None else obstacle_band
            self._contact_acc.onsets_of(w, contact_keys, begins, obstacle_touching, band, count=dt > 0)

    def observe_filter(self, stats: FilterStats) -> None:
        """Accumulate one step of the safety filter (``swarm_env.safety.FilterStats``, (E, N))."""
        self._filter[:, 0] += self.N
        self._filter[:, 1] += np.count_nonzero(stats.changed, axis=-1)
        self._filter[:, 2] += stats.correction.sum(axis=-1)
        self._filter[:, 3] += np.count_nonzero(stats.infeasible, axis=-1)

    def _filter_summary(self, e: int) -> dict[str, float]:
        if not self.filter_metrics:
            return {}
        steps, changed, correction, infeasible = self._filter[e]
        total = max(steps, 1.0)
        return dict(
            zip(
                FILTER_METRICS,
                (float(changed / total), float(correction / total), float(infeasible / total)),
                strict=True,
            )
        )

    def _contact_summary(self, e: int) -> dict[str, float]:
        return self._contact_acc.summary(e, self._ever_alive[e])

    def summary(self, world: int = 0) -> dict[str, float | int | bool | None]:
        """The metrics of one world as plain Python values (see the module table)."""
        e = world
        steps = max(int(self._steps[e]), 1)
        in_tail = self._ring_time[e] > self._time[e] - self.tail_seconds + 1e-9
        tail = self._ring_frac[e][in_tail].mean() if in_tail.any() else float(self._inside_now[e])
        t_all = self._all_inside_time[e]
        inside = self._inside[e : e + 1]
        uni = np.nan if self._pairs is None else _variation(inside, self._pairs.nearest_among(inside, e))[0]
        sep = self._min_sep[e]
        conv = self._converged_since[e]
        return {
            "inside_fraction": float(self._inside_now[e]),
            "inside_fraction_tail": float(tail),
            "all_inside_time": None if np.isnan(t_all) else float(t_all),
            "converged": bool(self._converged[e]),
            "min_separation": None if not np.isfinite(sep) else float(sep),
            "collisions": int(self._collisions[e]),
            "obstacle_contacts": int(self._contacts[e]),
            **self._contact_summary(e),
            "uniformity": None if np.isnan(uni) else float(uni),
            **self._shape_quality(e),
            "connectivity": (
                float(self._conn_connected[e] / self._conn_samples[e]) if self._conn_samples[e] else None
            ),
            "min_lambda2": float(self._min_lambda2[e]) if self._conn_samples[e] else None,
            "convergence_time": None if np.isnan(conv) else float(conv),
            "mean_path_length": float(self._path[e][self._ever_alive[e]].mean())
            if self._ever_alive[e].any()
            else 0.0,
            "control_effort": float(self._effort[e] / steps),
            "time": float(self._time[e]),
            **self._filter_summary(e),
        }

    def _shape_quality(self, e: int) -> dict[str, float | None]:
        """coverage and shape_error of world ``e`` now (None before the first view or without a
        sensing radius)."""
        if self.sensing_radius is None or self._positions is None or self._contour is None:
            return {"coverage": None, "shape_error": None}
        p = self._positions[e : e + 1][:, self._alive[e]]  # the alive robots (swarm_env.membership)
        if p.shape[1] == 0:
            return {"coverage": 0.0, "shape_error": None}
        samples, sample_inside = quality.area_samples(self._contour[e : e + 1])
        return {
            "coverage": float(quality.coverage(p, samples, sample_inside, self.sensing_radius)[0]),
            "shape_error": float(quality.shape_error(p, samples, sample_inside)[0]),
        }


class _ContactAccumulator:
    """The harm metrics of issue 17 (contact times, penetrations, collided fraction) for E
    worlds, from the world's own contact state (``World.robot_touching`` ...). Self-contained:
    it needs no pair distances, so the dense and cell-list paths share it."""

    def __init__(self, E: int, N: int) -> None:
        self.N = N
        self.robot_time = np.zeros(E)
        self.obstacle_time = np.zeros(E)
        self.robot_pen = np.zeros(E)
        self.obstacle_pen = np.zeros(E)
        self.ever = np.zeros((E, N), dtype=bool)
        self.onsets = np.zeros(E, dtype=np.int64)
        self.obstacle_onsets = np.zeros(E, dtype=np.int64)
        self.in_contact = np.zeros(0, dtype=np.int64)  # pairs in contact (hysteresis), sorted keys
        self.on_obstacle = np.zeros((E, N), dtype=bool)

    def reset(self, w: np.ndarray) -> None:
        for arr in (
            self.robot_time,
            self.obstacle_time,
            self.robot_pen,
            self.obstacle_pen,
            self.ever,
            self.onsets,
            self.obstacle_onsets,
            self.on_obstacle,
        ):
            arr[w] = 0
        self.in_contact = self.in_contact[~np.isin(self.in_contact // (self.N * self.N), w)]

    def onsets_of(self, w, keys, begins, obstacle_begins, obstacle_band, count: bool) -> None:
        """Contact onsets with hysteresis of the worlds w: ``keys`` (sorted) the pairs within the
        contact band, ``begins`` (bool per key) those closer than 2 r; ``obstacle_begins`` and
        ``obstacle_band`` (W, N) the same for the walls. ``count`` False (the start state): the
        contacts present are recorded, not counted."""
        NN = self.N * self.N
        mine = np.isin(keys // NN, w)
        keys, begins = keys[mine], np.asarray(begins, dtype=bool)[mine]
        held = np.isin(keys, self.in_contact, assume_unique=True)
        now = keys[begins | held]
        if count:
            new = now[~np.isin(now, self.in_contact, assume_unique=True)]
            if len(new):
                self.onsets += np.bincount(new // NN, minlength=len(self.onsets))
        self.in_contact = np.union1d(self.in_contact[~np.isin(self.in_contact // NN, w)], now)
        on = obstacle_begins | (self.on_obstacle[w] & obstacle_band)
        if count:
            self.obstacle_onsets[w] += np.count_nonzero(on & ~self.on_obstacle[w], axis=-1)
        self.on_obstacle[w] = on

    def observe(self, w, touching, obstacle_touching, robot_pen, obstacle_pen, dt: float, alive) -> None:
        if dt:
            count = _count(alive)
            self.robot_time[w] += dt * np.count_nonzero(touching, axis=-1) / count
            self.obstacle_time[w] += dt * np.count_nonzero(obstacle_touching, axis=-1) / count
        self.robot_pen[w] = np.maximum(self.robot_pen[w], robot_pen)
        self.obstacle_pen[w] = np.maximum(self.obstacle_pen[w], obstacle_pen)
        self.ever[w] |= touching

    def summary(self, e: int, ever_alive: np.ndarray) -> dict[str, float]:
        ever = self.ever[e][ever_alive]
        return {
            "contact_time": float(self.robot_time[e]),
            "obstacle_contact_time": float(self.obstacle_time[e]),
            "max_robot_penetration": float(self.robot_pen[e]),
            "max_obstacle_penetration": float(self.obstacle_pen[e]),
            "collided_fraction": float(ever.mean()) if len(ever) else 0.0,
            "contact_onsets": int(self.onsets[e]),
            "obstacle_contact_onsets": int(self.obstacle_onsets[e]),
        }


def _count(alive: np.ndarray) -> np.ndarray:
    """(W,) alive robots per world, at least 1 (a divisor that never gives NaN)."""
    return np.maximum(np.count_nonzero(alive, axis=-1), 1)


def _variation(inside: np.ndarray, nn: np.ndarray) -> np.ndarray:
    """CV of the nearest-neighbour distances ``nn`` (E, N) (inf for robots outside or alone)
    of the robots inside, per world (E,); NaN if fewer than two."""
    return quality.variation(inside, nn)
