"""The Renderer: frame shape and type, robots at the right pixels, trails, every scenario."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pygame")

from swarm_env.catalogue import make_scenario, scenario_names  # noqa: E402
from swarm_env.controller import potential_field_force  # noqa: E402
from swarm_env.render import (  # noqa: E402
    OBSTACLE_FILL,
    ROBOT_INSIDE,
    ROBOT_OUTSIDE,
    Renderer,
    unique_vertices,
)
from swarm_env.world import World  # noqa: E402


def _world(name: str, num_worlds: int = 1, seed: int = 0):
    sc = make_scenario(name)
    w = World(sc.world_config(), num_worlds)
    rng = np.random.default_rng(seed)
    w.reset(np.stack([sc.initial_positions(rng, w.contour_vertices[e]) for e in range(num_worlds)]))
    return sc, w


def _step(sc, w, renderer=None, steps=1):
    for _ in range(steps):
        w.step(potential_field_force(w, sc.params, sc.variants))
        if renderer is not None:
            renderer.record()


def _near(frame, xy, colour, half=2):
    x, y = np.round(xy).astype(int)
    patch = frame[max(y - half, 0) : y + half + 1, max(x - half, 0) : x + half + 1].reshape(-1, 3)
    return np.any(np.all(np.abs(patch.astype(int) - np.array(colour)) <= 10, axis=1))


def test_frame_shape_dtype_and_changes_when_robots_move():
    sc, w = _world("obstacles")
    r = Renderer(w, width=320, height=240)
    r.reset()
    r.record()
    f0 = r.rgb_array()
    assert f0.shape == (240, 320, 3) and f0.dtype == np.uint8
    assert np.array_equal(f0, r.rgb_array())  # drawing twice gives the same frame
    _step(sc, w, r, steps=20)
    assert not np.array_equal(f0, r.rgb_array())
    r.close()


def test_robot_drawn_at_expected_pixel_with_inside_colour():
    sc, w = _world("convergence")
    r = Renderer(w, width=400, height=400, trail_length=0, view=(-200.0, 200.0, -200.0, 200.0))
    r.reset()
    pos = np.zeros((1, sc.num_robots, 2))
    pos[0, :, 0] = np.linspace(-180, -150, sc.num_robots)
    pos[0, :, 1] = -190.0  # far below the shape: outside
    pos[0, 0] = (0.0, 0.0)  # the shape's centre: inside
    pos[0, 1] = (150.0, 160.0)  # outside (the square of circumradius 100 ends at ~71)
    w.reset(pos)
    assert w.inside[0, 0] and not w.inside[0, 1]
    frame = r.rgb_array()
    # the view is 400 m wide in 400 px: 1 px per metre, centre at (200, 200), y up
    assert np.allclose(r.to_pixels(np.array([0.0, 0.0])), (200, 200))
    assert np.allclose(r.to_pixels(np.array([150.0, 160.0])), (350, 40))
    assert _near(frame, (200, 200), ROBOT_INSIDE)
    assert _near(frame, (350, 40), ROBOT_OUTSIDE)
    assert not _near(frame, (350, 40), ROBOT_INSIDE)
    # empty background far from everything
    assert np.all(frame[390, 390] == 255)


def test_trails_grow_up_to_their_length_and_reset_clears_them():
    sc, w = _world("transition")
    r = Renderer(w, trail_length=5)
    r.reset()
    r.record()
    assert len(r.trails) == 1
    _step(sc, w, r, steps=8)
    assert len(r.trails) == 5
    assert np.array_equal(r.trails[-1], w.positions[0])
    r.reset()
    assert len(r.trails) == 0


def test_trail_is_drawn():
    sc, w = _world("obstacles")
    r = Renderer(w, width=300, height=300, trail_length=100)
    r.reset()
    r.record()
    _step(sc, w, r, steps=60)
    with_trail = r.rgb_array()
    r.trails.clear()
    assert not np.array_equal(with_trail, r.rgb_array())


def test_world_index_selects_the_world():
    sc, w = _world("convergence", num_worlds=2)
    frames = [Renderer(w, world_index=i, width=200, height=200).rgb_array() for i in range(2)]
    assert not np.array_equal(*frames)
    with pytest.raises(ValueError, match="world_index"):
        Renderer(w, world_index=2)


def test_invalid_arguments_raise():
    _, w = _world("transition")
    with pytest.raises(ValueError, match="view"):
        Renderer(w, view=(1.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="sensing_radius"):
        Renderer(w, sensing_radius=-1.0)
    with pytest.raises(ValueError, match="width"):
        Renderer(w, width=0)


def test_moving_target_view_follows_with_constant_scale():
    sc, w = _world("moving")
    r = Renderer(w, width=200, height=200)
    r.reset()
    scale = r._scale
    centre0 = r.to_pixels(w.contour_points[0].mean(axis=0))
    _step(sc, w, steps=200)
    assert r._scale == scale
    # the target stays on screen
    c = r.to_pixels(w.contour_points[0].mean(axis=0))
    assert np.all((c >= 0) & (c < 200)), (centre0, c)


def test_unique_vertices_drops_padding():
    v = np.array([[0, 0], [1, 0], [0, 1], [0, 1], [0, 1]], dtype=float)
    assert unique_vertices(v).shape == (3, 2)


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_renders(name):
    sc, w = _world(name)
    r = Renderer(w, width=160, height=160, sensing_radius=sc.params.R_s)
    r.reset()
    r.record()
    _step(sc, w, r, steps=3)
    frame = r.rgb_array()
    assert frame.shape == (160, 160, 3) and frame.dtype == np.uint8
    assert frame.min() < 255  # something was drawn
    # the robots' colours appear
    assert np.any(np.all(np.abs(frame.astype(int) - ROBOT_INSIDE) <= 10, axis=-1)) or np.any(
        np.all(np.abs(frame.astype(int) - ROBOT_OUTSIDE) <= 10, axis=-1)
    )
    r.close()


def test_frame_is_fast():
    import time

    sc, w = _world("convergence")
    r = Renderer(w, sensing_radius=10.0)
    r.reset()
    for _ in range(50):
        _step(sc, w, r)
    r.rgb_array()
    t0 = time.perf_counter()
    for _ in range(10):
        r.rgb_array()
    assert (time.perf_counter() - t0) / 10 < 0.1  # generous: ~2 ms measured


def test_show_and_close_with_a_dummy_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    _, w = _world("transition")
    r = Renderer(w, width=120, height=100)
    r.reset()
    r.show()
    r.show(fps=1000)
    r.close()
    r.close()  # closing twice is harmless
    assert r.rgb_array().shape == (100, 120, 3)  # still draws off-screen after close


# ---------------------------------------------------------------- animations, key, headless
def test_animation_writer_streams_a_gif_frame_by_frame(tmp_path):
    import imageio.v2 as imageio

    from swarm_env.render import AnimationWriter

    frames = [np.full((40, 60, 3), (20 * k, 100, 200), np.uint8) for k in range(5)]
    path = tmp_path / "a.gif"
    with AnimationWriter(path, fps=10) as writer:
        for k, frame in enumerate(frames):
            writer.append(frame)
            assert writer.frames == k + 1
            assert path.stat().st_size > 0  # written as it goes, not at the end
    back = imageio.mimread(path)
    assert len(back) == 5
    for a, b in zip(back, frames, strict=True):
        assert np.array_equal(a[..., :3], b)


def test_animation_writer_checks_format_and_writer_before_anything(tmp_path, monkeypatch):
    import sys

    from swarm_env.extras import MissingExtraError
    from swarm_env.render import AnimationWriter

    with pytest.raises(ValueError, match=r"animation formats are \['.gif', '.mp4'\]"):
        AnimationWriter(tmp_path / "a.avi")
    with pytest.raises(ValueError, match="fps must be a positive"):
        AnimationWriter(tmp_path / "a.gif", fps=0)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(
        MissingExtraError, match=r'imageio-ffmpeg .*pip install "swarm-formation-env\[video\]"'
    ):
        AnimationWriter(tmp_path / "a.mp4")
    assert not list(tmp_path.iterdir())


def test_scale_bar_lengths_are_round():
    from swarm_env.render import scale_bar_length

    assert [scale_bar_length(x) for x in (0.7, 1.0, 3.3, 19.9, 20.0, 49, 120)] == [0.5, 1, 2, 10, 20, 20, 100]
    with pytest.raises(ValueError):
        scale_bar_length(0.0)


def test_frames_carry_a_scale_bar_and_a_colour_key():
    sc, w = _world("obstacles")
    r = Renderer(w, width=320, height=320, trail_length=0)
    r.reset()
    frame = r.rgb_array()
    bottom = frame[-80:]
    # the key's swatches use the robot colours and the obstacle gray, the bar is text-coloured
    for colour in (ROBOT_INSIDE, ROBOT_OUTSIDE, OBSTACLE_FILL):
        assert np.all(bottom == colour, axis=-1).any(), colour
    assert np.all(frame[-20:, :60] == (20, 20, 20), axis=-1).sum() > 20


def test_human_mode_without_a_display_raises(monkeypatch):
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    _, w = _world("transition")
    r = Renderer(w, width=60, height=60)
    r.reset()
    with pytest.raises(RuntimeError, match="needs a display"):
        r.show()


def test_animation_writer_writes_an_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as imageio

    from swarm_env.render import AnimationWriter

    path = tmp_path / "a.mp4"
    with AnimationWriter(path, fps=10) as writer:
        for k in range(6):
            writer.append(np.full((48, 64, 3), 40 * k, np.uint8))
    frames = imageio.mimread(path)
    assert len(frames) == 6 and frames[0].shape == (48, 64, 3)
    assert abs(int(frames[-1].mean()) - 200) <= 3  # lossy, but the grey level survives
