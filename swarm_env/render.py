"""Frames of a running world: ``rgb_array`` images and a ``human`` window (pygame).

| import                              | needs                                        |
|-------------------------------------|----------------------------------------------|
| ``from swarm_env.render import Renderer`` | numpy only; pygame is imported on first draw |

One ``Renderer`` draws one world of a batched :class:`~swarm_env.world.World`. The frame
shows, back to front: the target contour as it is now (moved and deformed, filled lightly),
obstacles and channel walls (gray), optional sensing-radius circles, the recent trail of each
robot, the robots (blue inside the shape, orange outside) and a line of text with the time,
the number of robots inside and, with a channel, the compression a (eq. 62).

View: with a static target the camera is fixed and contains the initial robots, every
scheduled shape and the obstacles. With a moving target the scale is fixed at ``reset()`` (so
distances on screen stay comparable) and the centre follows, each frame, the midpoint of the
robots' mean and the target's centre. An explicit ``view`` overrides both.

Drawing is off-screen on a pygame ``Surface``, which needs no display; only ``show()`` opens
a window. Usage::

    renderer = Renderer(world, sensing_radius=10.0)
    renderer.reset()                 # after world.reset(...)
    renderer.record()                # after world.reset and after every world.step
    frame = renderer.rgb_array()     # (height, width, 3) uint8
    renderer.show()                  # render_mode "human"
    renderer.close()
"""

from __future__ import annotations

import os
from collections import deque
from typing import Any

import numpy as np

from swarm_env.extras import require
from swarm_env.geometry import unique_vertices
from swarm_env.world import World

__all__ = ["Renderer", "AnimationWriter", "ANIMATION_FORMATS", "scale_bar_length", "unique_vertices"]

# SDL video drivers that show nothing; used only when asked for by SDL_VIDEODRIVER
_HEADLESS_DRIVERS = ("dummy", "offscreen")

# the animation formats AnimationWriter writes: the module each needs and the extra that has it
ANIMATION_FORMATS = {".gif": ("PIL", "viz"), ".mp4": ("imageio_ffmpeg", "video")}

BACKGROUND = (255, 255, 255)
CONTOUR_FILL = (214, 230, 250)
CONTOUR_EDGE = (40, 90, 170)
OBSTACLE_FILL = (150, 150, 150)
OBSTACLE_EDGE = (90, 90, 90)
SENSING = (225, 225, 225)
ROBOT_INSIDE = (20, 70, 200)
ROBOT_OUTSIDE = (235, 110, 0)
ROBOT_STOPPED = (120, 120, 120)  # a failed robot left as a static body (swarm_env.membership)
TRAIL_INSIDE = (150, 175, 230)
TRAIL_OUTSIDE = (245, 190, 140)
TEXT = (20, 20, 20)


def _import_pygame() -> Any:
    """pygame, imported on first use, with the install hint if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    return require("pygame", "viz", "rendering")


def scale_bar_length(target: float) -> float:
    """The largest round length 1, 2 or 5 x 10^k (m) not above ``target`` (> 0)."""
    if not (np.isfinite(target) and target > 0):
        raise ValueError(f"scale bar target length must be a positive number of metres, got {target!r}")
    power = 10.0 ** np.floor(np.log10(target))
    for step in (5.0, 2.0, 1.0):
        if step * power <= target * (1 + 1e-12):
            return float(step * power)
    return float(power)  # pragma: no cover - 1 x 10^floor(log10) <= target always


class Renderer:
    """Draws world ``world_index`` of ``world`` into (height, width, 3) uint8 frames.

    Args:
        world: the batched world to draw (read only).
        world_index: which of its E worlds to draw.
        width, height: frame size in pixels.
        trail_length: how many recorded positions each trail keeps (0 disables trails).
        sensing_radius: draw a circle of this radius (m) round every robot; None draws none.
        view: fixed world-frame window (x_min, x_max, y_min, y_max) in metres; None chooses
            one automatically (see the module docstring). Its aspect is kept: the window is
            widened to the frame's aspect, never stretched.

    Raises:
        ValueError: world_index out of range, non-positive size, negative trail length,
            non-positive sensing radius, or an empty or non-finite view.
    """

    def __init__(
        self,
        world: World,
        world_index: int = 0,
        width: int = 640,
        height: int = 640,
        trail_length: int = 200,
        sensing_radius: float | None = None,
        view: tuple[float, float, float, float] | None = None,
    ) -> None:
        if int(world_index) != world_index or not 0 <= world_index < world.num_worlds:
            raise ValueError(
                f"world_index must be an integer in [0, {world.num_worlds}), got {world_index!r}"
            )
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise ValueError(f"width and height must be positive integers, got {width!r} x {height!r}")
        if int(trail_length) != trail_length or trail_length < 0:
            raise ValueError(f"trail_length must be an integer >= 0, got {trail_length!r}")
        if sensing_radius is not None and not (np.isfinite(sensing_radius) and sensing_radius > 0):
            raise ValueError(f"sensing_radius must be > 0 or None, got {sensing_radius!r}")
        if view is not None:
            bounds = tuple(float(x) for x in view)
            if (
                len(bounds) != 4
                or not np.all(np.isfinite(bounds))
                or bounds[1] <= bounds[0]
                or bounds[3] <= bounds[2]
            ):
                raise ValueError(
                    f"view must be finite (x_min, x_max, y_min, y_max) with min < max, got {bounds!r}"
                )
            view = (bounds[0], bounds[1], bounds[2], bounds[3])
        self.world = world
        self.world_index = int(world_index)
        self.width, self.height = int(width), int(height)
        self.trail_length = int(trail_length)
        self.sensing_radius = None if sensing_radius is None else float(sensing_radius)
        self.view = view
        self.trails: deque[np.ndarray] = deque(maxlen=max(self.trail_length, 1))
        self._obstacles = [unique_vertices(o) for o in world.obstacle_polygons]
        self._scale: float | None = None  # pixels per metre
        self._centre = np.zeros(2)
        self._pygame: Any = None
        self._surface: Any = None
        self._font: Any = None
        self._window: Any = None
        self._clock: Any = None

    # ----------------------------------------------------------------- state
    @property
    def follows_target(self) -> bool:
        """True when the camera follows a moving target (no explicit view)."""
        return self.view is None and not self.world.config.motion.is_static

    def reset(self) -> None:
        """Clear the trails and choose the view for the world as it is now (call after
        ``world.reset``)."""
        self.trails.clear()
        self._choose_view()

    def record(self) -> None:
        """Append the current positions (N, 2) to the trails; call after every step."""
        if self.trail_length > 0:
            self.trails.append(self.world.positions[self.world_index].copy())

    # ----------------------------------------------------------------- view
    def _choose_view(self) -> None:
        if self.view is not None:
            x0, x1, y0, y1 = self.view
            self._set_window(np.array([(x0 + x1) / 2, (y0 + y1) / 2]), (x1 - x0) / 2, (y1 - y0) / 2)
            return
        w, i = self.world, self.world_index
        pts = [w.positions[i], unique_vertices(w.contour_vertices[i])]
        # every shape this world can hold this episode at the current pose, undeformed
        cos, sin = np.cos(w.theta[i]), np.sin(w.theta[i])
        rot = np.array([[cos, -sin], [sin, cos]])
        own = w.shape_frame_vertices(i)
        for v in own:
            pts.append(v @ rot.T + w.origin[i])
        if self.follows_target:
            # constant scale from the robots and the shape (in any rotation: its enclosing
            # circle, stretched by up to 1 / a in a channel), seen from the per-frame centre;
            # obstacles scroll past and do not widen the view
            centre = self._follow_centre()
            if w.per_world_shapes:
                radius = float(w.radius[i])
            else:
                radius = float(np.max(w.shape_circle_radius) * w.shape_scale[i])
            if w.config.channel is not None:
                radius *= max(1.0, 2 * radius / w.config.channel.width)
            half = np.full(2, max(float(np.max(np.abs(np.concatenate(pts) - centre))), radius))
        else:
            allp = np.concatenate(pts + self._obstacles)
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            centre, half = (lo + hi) / 2, (hi - lo) / 2
        half = half * 1.08 + 2.0
        self._set_window(centre, half[0], half[1])

    def _set_window(self, centre: np.ndarray, half_x: float, half_y: float) -> None:
        self._centre = np.asarray(centre, dtype=np.float64)
        self._scale = float(min(self.width / (2 * half_x), self.height / (2 * half_y)))

    def _pixels_per_metre(self) -> float:
        """The view's scale, choosing the view first if none is chosen yet."""
        if self._scale is None:
            self._choose_view()
        assert self._scale is not None, "_choose_view sets the scale"
        return self._scale

    def _follow_centre(self) -> np.ndarray:
        w, i = self.world, self.world_index
        return 0.5 * (w.positions[i].mean(axis=0) + w.contour_points[i].mean(axis=0))

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """World-frame points (..., 2) in metres -> pixel coordinates (..., 2), y downwards."""
        scale = self._pixels_per_metre()
        centre = self._follow_centre() if self.follows_target else self._centre
        p = (np.asarray(points, dtype=np.float64) - centre) * scale
        return np.stack([self.width / 2 + p[..., 0], self.height / 2 - p[..., 1]], axis=-1)

    # ----------------------------------------------------------------- drawing
    def _ensure_surface(self) -> Any:
        if self._surface is None:
            pg = self._pygame = _import_pygame()
            self._surface = pg.Surface((self.width, self.height))
            try:
                pg.font.init()
                self._font = pg.font.Font(None, max(14, self.height // 32))
            except Exception:  # no SDL_ttf: frames without text
                self._font = None
        return self._surface

    def draw(self) -> Any:
        """Draw the current state onto the off-screen pygame Surface and return it."""
        surf = self._ensure_surface()
        pg = self._pygame
        from pygame import gfxdraw

        w, i = self.world, self.world_index
        scale = self._pixels_per_metre()
        centre = self._follow_centre() if self.follows_target else self._centre

        def px(points: np.ndarray) -> np.ndarray:
            p = (points - centre) * scale
            return np.stack([self.width / 2 + p[..., 0], self.height / 2 - p[..., 1]], axis=-1)

        surf.fill(BACKGROUND)
        contour = px(unique_vertices(w.contour_vertices[i])).tolist()
        if len(contour) >= 3:
            pg.draw.polygon(surf, CONTOUR_FILL, contour)
        for obs in self._obstacles:
            poly = px(obs).tolist()
            pg.draw.polygon(surf, OBSTACLE_FILL, poly)
            pg.draw.polygon(surf, OBSTACLE_EDGE, poly, 1)
        if len(contour) >= 3:
            pg.draw.lines(surf, CONTOUR_EDGE, True, contour, 2)

        pos = px(w.positions[i])
        inside = w.inside[i]
        ipos = np.round(pos).astype(np.int64)
        if self.sensing_radius is not None:
            r = int(round(self.sensing_radius * scale))
            if r >= 1:
                for x, y in ipos.tolist():
                    pg.draw.circle(surf, SENSING, (x, y), r, 1)
        if len(self.trails) >= 2:
            trail = px(np.stack(self.trails, axis=1))  # (N, T, 2)
            for n in range(trail.shape[0]):
                colour = TRAIL_INSIDE if inside[n] else TRAIL_OUTSIDE
                pg.draw.lines(surf, colour, False, trail[n].tolist(), 1)
        radius = max(3, int(round(w.config.robot.body_radius * scale)))
        alive, present = w.alive[i].tolist(), w.present[i].tolist()  # failed, absent robots
        for (x, y), ins, live, here in zip(ipos.tolist(), inside.tolist(), alive, present, strict=True):
            if here and -radius <= x < self.width + radius and -radius <= y < self.height + radius:
                colour = (ROBOT_INSIDE if ins else ROBOT_OUTSIDE) if live else ROBOT_STOPPED
                gfxdraw.filled_circle(surf, x, y, radius, colour)
                gfxdraw.aacircle(surf, x, y, radius, colour)

        if self._font is not None:
            text = (
                f"t = {w.time[i]:6.2f} s   inside {int((inside & w.alive[i]).sum())}/{int(w.alive[i].sum())}"
            )
            if w.config.channel is not None:
                text += f"   a = {w.compression[i]:.3f}"
            label = self._font.render(text, True, TEXT, BACKGROUND)
            surf.blit(label, (6, 6))
        self._draw_scale_bar(surf, scale)
        self._draw_key(surf, has_obstacles=bool(self._obstacles))
        return surf

    def _draw_scale_bar(self, surf: Any, scale: float) -> None:
        """A bar of a round length (1, 2 or 5 x 10^k m, about a fifth of the width), bottom left."""
        pg = self._pygame
        metres = scale_bar_length(0.2 * self.width / scale)
        length = int(round(metres * scale))
        x0, y = 10, self.height - 12
        pg.draw.line(surf, TEXT, (x0, y), (x0 + length, y), 2)
        for x in (x0, x0 + length):
            pg.draw.line(surf, TEXT, (x, y - 4), (x, y + 1), 2)
        if self._font is not None:
            label = self._font.render(f"{metres:g} m", True, TEXT, BACKGROUND)
            surf.blit(label, (x0 + length + 6, y - label.get_height() // 2))

    def _draw_key(self, surf: Any, has_obstacles: bool) -> None:
        """The colour key, bottom right: robots inside / outside, the target, obstacles."""
        if self._font is None:
            return
        pg = self._pygame
        entries = [("robot inside", ROBOT_INSIDE, "dot"), ("robot outside", ROBOT_OUTSIDE, "dot")]
        entries.append(("target shape", CONTOUR_EDGE, "box"))
        if has_obstacles:
            entries.append(("obstacle / wall", OBSTACLE_FILL, "box"))
        labels = [self._font.render(text, True, TEXT, BACKGROUND) for text, _, _ in entries]
        line = max(lab.get_height() for lab in labels) + 2
        width = max(lab.get_width() for lab in labels) + 22
        x0, y0 = self.width - width - 8, self.height - line * len(entries) - 6
        for k, ((_, colour, kind), label) in enumerate(zip(entries, labels, strict=True)):
            y = y0 + k * line
            cy = y + label.get_height() // 2
            if kind == "dot":
                pg.draw.circle(surf, colour, (x0 + 7, cy), 5)
            else:
                fill = CONTOUR_FILL if colour == CONTOUR_EDGE else colour
                pg.draw.rect(surf, fill, (x0 + 1, cy - 5, 12, 10))
                pg.draw.rect(surf, colour, (x0 + 1, cy - 5, 12, 10), 1)
            surf.blit(label, (x0 + 20, y))

    def rgb_array(self) -> np.ndarray:
        """The current frame, (height, width, 3) uint8, drawn off-screen (no display needed)."""
        surf = self.draw()
        buf = self._pygame.image.tobytes(surf, "RGB")
        return np.frombuffer(buf, dtype=np.uint8).reshape(self.height, self.width, 3).copy()

    def frame(self, mode: str, fps: float | None = None) -> np.ndarray | None:
        """The one render-mode dispatch of the envs (``FormationEnv.render``,
        ``agents.sb3.SwarmVecEnv.render_world``): "rgb_array" returns the frame, "human" shows
        it (paced to ``fps``) and returns None."""
        if mode == "rgb_array":
            return self.rgb_array()
        if mode == "human":
            self.show(fps=fps)
            return None
        raise ValueError(f"unknown render mode {mode!r}; use 'rgb_array' or 'human'")

    # ----------------------------------------------------------------- window
    def show(self, fps: float | None = None) -> None:
        """Draw the current frame into a window (render_mode "human"); opens it on first call.

        Args:
            fps: if given, wait so that calls come at most ``fps`` times a second.

        Raises:
            RuntimeError: no display is available (use render_mode "rgb_array" instead).
        """
        surf = self.draw()
        pg = self._pygame
        if self._window is None:
            try:
                pg.display.init()
                driver = pg.display.get_driver()
                asked = os.environ.get("SDL_VIDEODRIVER", "")
                if driver in _HEADLESS_DRIVERS and driver != asked:
                    # SDL fell back to a driver that shows nothing: say so instead of drawing nowhere
                    pg.display.quit()
                    raise pg.error(f"SDL found no display and fell back to its {driver!r} driver")
                self._window = pg.display.set_mode((self.width, self.height))
            except pg.error as exc:
                raise RuntimeError(
                    f"render_mode 'human' needs a display ({exc}); use render_mode 'rgb_array' on a "
                    "headless machine (or set SDL_VIDEODRIVER=dummy to draw nowhere on purpose)"
                ) from exc
            pg.display.set_caption("swarm formation")
            self._clock = pg.time.Clock()
        for event in pg.event.get():
            if event.type == pg.QUIT:
                self.close()
                return
        self._window.blit(surf, (0, 0))
        pg.display.flip()
        if fps is not None and fps > 0:
            self._clock.tick(fps)

    def close(self) -> None:
        """Close the window, if one was opened, and free the surface."""
        if self._window is not None and self._pygame is not None:
            self._pygame.display.quit()
        self._window = None
        self._clock = None
        self._surface = None
        self._font = None


class AnimationWriter:
    """Streams frames to an animated ``.gif`` (Pillow; the viz extra) or ``.mp4`` (imageio-ffmpeg;
    the video extra) file.

    Frames are written as they come, never held in memory. The format and its writer are
    checked when the writer is made, before anything is simulated.

        with AnimationWriter("channel.gif", fps=20) as writer:
            for frame in frames:           # (height, width, 3) uint8
                writer.append(frame)

    Args:
        path: the output file; its suffix picks the format (``ANIMATION_FORMATS``).
        fps: frames per second of the animation.

    Raises:
        ValueError: an unsupported suffix or a non-positive fps.
        MissingExtraError: the format's writer is not installed (the message says which extra).
    """

    def __init__(self, path: str | os.PathLike, fps: float = 20.0) -> None:
        from pathlib import Path

        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in ANIMATION_FORMATS:
            raise ValueError(
                f"cannot write {str(self.path)!r}: the animation formats are {sorted(ANIMATION_FORMATS)}"
            )
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        self.fps = float(fps)
        self.suffix = suffix
        self.frames = 0
        self._file: Any = None
        self._mp4: Any = None
        module, extra = ANIMATION_FORMATS[suffix]
        require(module, extra, f"writing {suffix} animations")

    def __enter__(self) -> AnimationWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def append(self, frame: np.ndarray) -> None:
        """Write one (height, width, 3) uint8 frame."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[-1] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"a frame must be (height, width, 3) uint8, got {frame.shape} {frame.dtype}")
        if self.suffix == ".gif":
            self._append_gif(frame)
        else:
            self._append_mp4(frame)
        self.frames += 1

    def _append_gif(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        image = Image.fromarray(frame).quantize(256)  # each frame its own palette (exact for our colours)
        duration = int(round(1000.0 / self.fps))
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("wb")
            header, _ = GifImagePlugin.getheader(image, None, {"loop": 0, "duration": duration})
            for chunk in header:
                self._file.write(chunk)
        chunks = GifImagePlugin.getdata(
            image, (0, 0), duration=duration, disposal=1, include_color_table=True
        )
        for chunk in chunks:
            self._file.write(chunk)
        self._file.flush()  # on disk as it goes: nothing of the animation is held in memory

    def _append_mp4(self, frame: np.ndarray) -> None:
        if self._mp4 is None:
            import imageio.v2 as imageio

            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._mp4 = imageio.get_writer(self.path, fps=self.fps, macro_block_size=1)
        self._mp4.append_data(frame)

    def close(self) -> None:
        """Finish the file (a GIF's trailer; the mp4's container)."""
        if self._file is not None:
            self._file.write(b";")
            self._file.close()
            self._file = None
        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
