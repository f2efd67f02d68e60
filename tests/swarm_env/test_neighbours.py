"""The cell list against the dense (E, N, N) reference: the same pairs, the truncated eq. 10 / 38
within its bound, the same k nearest neighbours (order and ties), the same metrics and episodes."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_env import forces, geometry, neighbours
from swarm_env.core import SwarmCore, make_config
from swarm_env.forces import ForceParams
from swarm_env.observations import _nearest_k
from swarm_env.scenarios import Layout


def _layouts():
    """(name, positions (E, N, 2)): random, a lattice (exact distance ties), coincident robots,
    clusters far apart, a line."""
    rng = np.random.default_rng(7)
    g = np.arange(12) * 3.0
    lattice = np.stack(np.meshgrid(g, g), -1).reshape(1, -1, 2)
    coincident = rng.uniform(0, 30, (2, 60, 2))
    coincident[:, 10] = coincident[:, 11] = coincident[:, 12]
    clusters = np.concatenate([rng.normal(0, 2, (1, 40, 2)), rng.normal(500, 2, (1, 40, 2))], axis=1)
    line = np.stack([np.arange(50) * 4.0, np.zeros(50)], -1)[None]
    return [
        ("random", rng.uniform(-40, 40, (3, 150, 2))),
        ("lattice", lattice),
        ("coincident", coincident),
        ("clusters", clusters),
        ("line", line),
    ]


LAYOUTS = _layouts()


def _brute_pairs(p: np.ndarray, r: float) -> set[tuple[int, int]]:
    d = geometry.pairwise_distances(p)
    E, N, _ = p.shape
    e, i, j = np.nonzero(d <= r)
    return {(int(a * N + b), int(a * N + c)) for a, b, c in zip(e, i, j, strict=True)}


@pytest.mark.parametrize(("name", "p"), LAYOUTS, ids=[n for n, _ in LAYOUTS])
@pytest.mark.parametrize("cell", [0.7, 2.0, 6.0, 25.0])
def test_cell_list_finds_exactly_the_pairs_within_the_radius(name, p, cell):
    cells = neighbours.CellList(p, cell_size=cell)
    r = 6.0
    want = _brute_pairs(p, r)
    full = [
        (int(cells.sorted[a]), int(cells.sorted[b]))
        for pr in cells.pairs(r, half=False)
        for a, b in zip(pr.i, pr.j, strict=True)
    ]
    assert len(full) == len(set(full)) and set(full) == want
    half = [
        tuple(sorted((int(cells.sorted[a]), int(cells.sorted[b]))))
        for pr in cells.pairs(r)
        for a, b in zip(pr.i, pr.j, strict=True)
    ]
    assert len(half) == len(set(half)) and set(half) == {(a, b) for a, b in want if a < b}
    d_dense = geometry.pairwise_distances(p).reshape(-1, p.shape[1])
    for pr in cells.pairs(r, half=False):  # distances bit for bit the dense ones
        i, j = cells.sorted[pr.i], cells.sorted[pr.j]
        assert np.array_equal(pr.d, d_dense[i, j % p.shape[1]])


def test_cell_list_blocks_bound_the_pairs_and_lose_none(monkeypatch):
    monkeypatch.setattr(neighbours, "MAX_PAIRS", 500)
    p = LAYOUTS[0][1]
    cells = neighbours.CellList(p, cell_size=3.0)
    blocks = list(cells.pairs(6.0, half=False))
    assert len(blocks) > 3
    got = {
        (int(cells.sorted[a]), int(cells.sorted[b])) for pr in blocks for a, b in zip(pr.i, pr.j, strict=True)
    }
    assert got == _brute_pairs(p, 6.0)


@pytest.mark.parametrize(("name", "p"), LAYOUTS, ids=[n for n, _ in LAYOUTS])
@pytest.mark.parametrize("diameter", [0.0, 1.5])
def test_truncated_member_repulsion_is_within_the_dropped_terms_of_the_dense_sum(name, p, diameter):
    params = ForceParams(beta_m=0.5, k_m=80.0)
    dense = forces.member_repulsion(p, params, diameter, method="dense")
    cells = forces.member_repulsion(p, params, diameter, method="cells")
    # the error is at most the sum of the magnitudes of the dropped terms (each < 1e-6 k_m)
    d = geometry.pairwise_distances(p)
    r_c = neighbours.member_cutoff(params.beta_m, diameter)
    dropped = np.where(np.isfinite(d) & (d > r_c), params.k_m * np.exp(-params.beta_m * (d - diameter)), 0.0)
    bound = dropped.sum(axis=-1) + 1e-12 * np.abs(dense).sum(axis=-1).clip(1.0)
    err = np.linalg.norm(cells - dense, axis=-1)
    assert np.all(err <= bound), (err.max(), bound.min())
    assert np.all(np.isfinite(cells))
    if name == "coincident":  # coincident robots push each other with zero, like the dense sum
        two = np.array([[[1.0, 2.0], [1.0, 2.0]]])
        assert np.array_equal(
            forces.member_repulsion(two, params, diameter, method="cells"), np.zeros((1, 2, 2))
        )


def test_truncation_error_against_a_dense_sum_on_a_swarm():
    """1,000 robots 6 m apart at the swarm scenario's beta_m: the truncated sum within 1e-6 k_m
    per dropped neighbour; the documented bound 2 pi rho k_m tol (r_c / beta_m + 1 / beta_m^2)."""
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 6.0 * np.sqrt(1000), (1, 1000, 2))
    params = ForceParams(beta_m=0.5, k_m=80.3)
    dense = forces.member_repulsion(p, params, method="dense")
    cells = forces.member_repulsion(p, params)  # auto: N > DENSE_MAX_ROBOTS takes the cell list
    tol, r_c = neighbours.MEMBER_TOLERANCE, neighbours.member_cutoff(0.5)
    bound = 2 * np.pi / 36.0 * params.k_m * tol * (r_c / 0.5 + 1 / 0.25)
    err = np.linalg.norm(cells - dense, axis=-1)
    assert err.max() < bound and err.max() > 0  # truncated, and within the bound
    assert err.max() < 1e-5 * np.linalg.norm(dense, axis=-1).max()


def test_member_repulsion_method_errors():
    p = np.zeros((1, 3, 2))
    with pytest.raises(ValueError, match="unknown member_repulsion method 'grid'"):
        forces.member_repulsion(p, ForceParams(), method="grid")
    with pytest.raises(ValueError, match="tolerance=0.1 applies to the cell list only"):
        forces.member_repulsion(p, ForceParams(), method="dense", tolerance=0.1)
    with pytest.raises(ValueError, match="tolerance must be in"):
        forces.member_repulsion(p, ForceParams(), method="cells", tolerance=2.0)
    with pytest.raises(ValueError, match="cell_size must be finite and > 0"):
        neighbours.CellList(p, cell_size=0.0)


@pytest.mark.parametrize(("name", "p"), LAYOUTS, ids=[n for n, _ in LAYOUTS])
@pytest.mark.parametrize("k", [1, 6, 12])
def test_nearest_k_equals_the_dense_path_with_ties_by_index(name, p, k):
    R = 7.0
    d = geometry.pairwise_distances(p)
    want_idx, want_valid = _nearest_k(d, k, R, ties_by_index=True)
    for method in ("dense", "cells"):  # the pairs object on both paths, as observations read it
        idx, valid = neighbours.PairView(p, 1.0, R, k, method=method).nearest()
        assert np.array_equal(valid, want_valid)
        assert np.array_equal(np.where(valid, idx, 0), np.where(want_valid, want_idx, 0))


@pytest.mark.parametrize(("name", "p"), LAYOUTS, ids=[n for n, _ in LAYOUTS])
def test_pair_view_is_the_same_on_both_paths(name, p):
    dense = neighbours.PairView(p, 3.5, 7.0, 6, method="dense")
    cells = neighbours.PairView(p, 3.5, 7.0, 6, method="cells")
    d = geometry.pairwise_distances(p)
    for view in (dense, cells):
        assert np.array_equal(view.collision_counts, (d < 3.5).sum(axis=-1))
        assert np.array_equal(view.min_separation, d.min(axis=(-1, -2)))
        assert np.array_equal(view.collision_keys, dense.collision_keys)
        assert np.array_equal(view.distances(), d) and np.array_equal(view.collision_pairs(), d < 3.5)
        members = np.zeros((1, p.shape[1]), bool)
        members[0, ::2] = True
        assert np.array_equal(view.nearest_among(members, 0), dense.nearest_among(members, 0))
    for r in (0.5, 3.0, 2.0 * 1.7):  # the contact query: every pair closer than r, each once
        e, i, j = np.nonzero(np.triu(d < r, k=1))
        for got in (dense.within(r), cells.within(r), neighbours.pairs_within(p, r, "cells")):
            assert [a.tolist() for a in got[:3]] == [e.tolist(), i.tolist(), j.tolist()]
            assert np.array_equal(got[3], d[e, i, j])  # bit for bit the dense distances
    with pytest.raises(ValueError, match="distance must be finite and > 0"):
        neighbours.pairs_within(p, 0.0)
    for bad in (-1.0, float("nan"), float("inf")):
        for view in (dense, cells):
            with pytest.raises(ValueError, match="distance must be finite and > 0"):
                view.within(bad)
    with pytest.raises(ValueError, match="unknown pair method 'grid'"):
        neighbours.PairView(p, 1.0, 7.0, 6, method="grid")  # type: ignore[arg-type]


def test_dense_ties_go_to_the_lower_index_and_untied_rows_are_unchanged():
    g = np.arange(6) * 2.0
    lattice = np.stack(np.meshgrid(g, g), -1).reshape(1, -1, 2)
    d = geometry.pairwise_distances(lattice)
    idx, valid = _nearest_k(d, 4, 100.0, ties_by_index=True)
    assert np.array_equal(idx, np.argsort(d, axis=-1, kind="stable")[..., :4])
    # robot 7 (row 1, column 1) has four neighbours at 2 m: 1, 6, 8, 13 in index order
    assert idx[0, 7].tolist() == [1, 6, 8, 13]
    rng = np.random.default_rng(1)
    for shape in [(2, 30, 30), (1, 100, 100)]:  # both the sort and the partition paths
        r = rng.uniform(0, 10, shape)
        assert all(
            np.array_equal(a, b)
            for a, b in zip(_nearest_k(r, 6, 5.0, True), _nearest_k(r, 6, 5.0), strict=True)
        )


def test_pair_summary_collisions_and_min_separation_match_the_dense_arrays():
    for _, p in LAYOUTS:
        E, N, _ = p.shape
        s = neighbours.PairSummary(p, 3.5, 7.0, 6)
        d = geometry.pairwise_distances(p)
        assert np.array_equal(s.collision_counts, (d < 3.5).sum(axis=-1))
        assert np.array_equal(s.min_separation, d.min(axis=(-1, -2)))
        e, i, j = np.nonzero(np.triu(d < 3.5, k=1))
        assert np.array_equal(s.collision_keys, np.sort((e * N + i) * N + j))
    far = np.array([[[0.0, 0.0], [300.0, 400.0], [0.0, 1000.0]]])  # no pair within the radius
    assert neighbours.PairSummary(far, 1.0, 10.0, 2).min_separation.tolist() == [500.0]


def test_nearest_distances_is_exact_for_a_subset():
    rng = np.random.default_rng(3)
    p = np.concatenate([rng.uniform(0, 50, (2, 80, 2)), rng.uniform(900, 1000, (2, 5, 2))], axis=1)
    members = rng.random((2, 85)) < 0.5
    members[1] = False
    members[1, [3, 84]] = True  # two members about 1.3 km apart
    d = geometry.pairwise_distances(p)
    d = np.where(members[:, :, None] & members[:, None, :], d, np.inf)
    want = np.where(members, d.min(axis=-1), np.inf)
    assert np.array_equal(neighbours.nearest_distances(p, members), want)
    lone = np.zeros((1, 4), bool)
    lone[0, 2] = True
    assert np.isinf(neighbours.nearest_distances(p[:1, :4], lone)).all()


# ---------------------------------------------------------------- the env on both paths
def _run(cells: bool, monkeypatch, steps: int = 40, **overrides):
    """A vector core stepped with the same random actions (no controller in the loop, so the
    trajectories are the same on both paths); returns the core, obs and rewards."""
    monkeypatch.setattr(neighbours, "DENSE_MAX_ROBOTS", 0 if cells else 10**9)
    core = SwarmCore(make_config("convergence", **overrides), num_worlds=3)
    assert core.dense_pairs is not cells
    obs = [core.reset(seeds=[1, 2, 3])]
    rng = np.random.default_rng(0)
    rewards = []
    for _ in range(steps):
        o, r, *_ = core.step(rng.uniform(-1, 1, (3, core.num_robots, 2)))
        obs.append(o)
        rewards.append(r)
    return core, np.array(obs), np.array(rewards)


def test_the_cell_list_path_gives_the_dense_paths_observations_rewards_and_metrics(monkeypatch):
    # 50 robots packed in a 25 m box: many collisions, neighbours within R_s, ties unlikely
    kw = dict(num_robots=50, layout=Layout("box", size=25.0), num_neighbours=8)
    dense, o_dense, r_dense = _run(False, monkeypatch, **kw)
    cells, o_cells, r_cells = _run(True, monkeypatch, **kw)
    L = dense.layout
    assert np.array_equal(o_dense[..., L.neighbours], o_cells[..., L.neighbours])
    assert np.array_equal(o_dense[..., : L.controller.start], o_cells[..., : L.controller.start])
    # the controller slice holds eq. 10 truncated at r_c = 276 m > the box: equal to rounding
    assert np.abs(o_dense[..., L.controller] - o_cells[..., L.controller]).max() < 1e-6
    assert np.array_equal(r_dense, r_cells)
    for e in range(3):
        m = dense.metrics.summary(e)
        assert m == cells.metrics.summary(e)
        assert m["collisions"] > 0 and m["uniformity"] is not None
    # the dense arrays are still there on demand
    assert np.array_equal(cells.pair_distances, dense.pair_distances)
    assert np.array_equal(cells.collision_pairs, dense.collision_pairs)


def test_the_cell_list_path_restarts_worlds_like_the_dense_path(monkeypatch):
    kw = dict(num_robots=40, layout=Layout("box", size=20.0), max_cycles=15)
    finals = []
    for cells in (False, True):
        monkeypatch.setattr(neighbours, "DENSE_MAX_ROBOTS", 0 if cells else 10**9)
        core = SwarmCore(make_config("convergence", **kw), num_worlds=2)
        core.reset(seeds=[4, 5])
        rng = np.random.default_rng(2)
        out = []
        for _ in range(15):
            core.step(rng.uniform(-1, 1, (2, 40, 2)))
        out.append(core.metrics.summary(0))
        core.reset(worlds=np.array([0]), seeds=[9])  # world 0 restarts, world 1 goes on
        for _ in range(10):
            core.step(rng.uniform(-1, 1, (2, 40, 2)))
        out += [core.metrics.summary(0), core.metrics.summary(1)]
        finals.append(out)
    assert finals[0] == finals[1]
