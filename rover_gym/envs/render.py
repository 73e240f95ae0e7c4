"""Top-down drawing of a rover on its path, from state arrays only (pygame, imported lazily).

Draws the reference path, the body, every wheel at its steering angle, each wheel's lateral
force as an arrow, the down-slope direction and the speed; on a height field the ground
under the view too, hill-shaded (lit from the north-west, 45 degrees up) with contour
lines every :data:`CONTOUR_INTERVAL` and the map's outside darkened. ``mode="rgb_array"``
returns an (H, W, 3) uint8 frame; ``mode="human"`` also shows it in a window.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .layout import Rover

__all__ = ["Renderer", "FRAME_SIZE", "CONTOUR_INTERVAL", "ground_shading"]

FRAME_SIZE = (480, 480)
VIEW_METRES = 14.0  # width of the view, centred on the rover
REGOLITH = (236, 226, 206)  # the ground's colour, level and in the open
CONTOUR_INTERVAL = 0.25  # m between the terrain's contour lines
_LIGHT = (-math.sqrt(0.5), math.sqrt(0.5), math.radians(45.0))  # from the north-west, 45 deg up


def ground_shading(field, cx: float, cy: float, width: float, samples: int) -> np.ndarray:
    """The ground of ``field`` (a :class:`~rover_gym.terrain.heightfield.HeightField`)
    over the square of side ``width`` (m) centred on (cx, cy), as an RGB array (samples,
    samples, 3) uint8, first row the top (largest y): the regolith colour times the hill
    shading n . L / sin(altitude) (1 on level ground; n the ground's normal, L the light's
    direction), a contour line (x 0.85) where the height crosses a multiple of
    :data:`CONTOUR_INTERVAL` towards the next sample right or down, and x 0.6 off the map."""
    half = 0.5 * width
    xs = cx + np.linspace(-half, half, samples)
    ys = cy + np.linspace(half, -half, samples)
    x, y = np.meshgrid(xs, ys)
    x_min, x_max, y_min, y_max = field.extent
    on_map = field.contains(x, y)
    x, y = np.clip(x, x_min, x_max), np.clip(y, y_min, y_max)
    z = field.height(x, y)
    gx, gy = field.gradient(x, y)
    lx, ly, altitude = _LIGHT
    lit = (math.sin(altitude) - math.cos(altitude) * (gx * lx + gy * ly)) / np.sqrt(
        1.0 + gx * gx + gy * gy
    )
    factor = np.clip(0.45 + 0.55 * lit / math.sin(altitude), 0.3, 1.1)
    band = np.floor(z / CONTOUR_INTERVAL)
    contour = np.zeros(z.shape, dtype=bool)
    contour[:, :-1] |= band[:, :-1] != band[:, 1:]
    contour[:-1, :] |= band[:-1, :] != band[1:, :]
    factor = factor * np.where(contour, 0.85, 1.0) * np.where(on_map, 1.0, 0.6)
    rgb = factor[..., None] * np.asarray(REGOLITH, dtype=float)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def _import_pygame():
    try:
        if "SDL_VIDEODRIVER" not in os.environ and not os.environ.get("DISPLAY"):
            os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the install
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'pygame is not installed: pip install "rover_gym[render]" (or pip install pygame)'
        ) from exc
    return pygame


class Renderer:
    """Draws one rover of a :class:`~rover_gym.envs.core.RoverCore`."""

    def __init__(self, cfg, mode: str = "rgb_array", size=FRAME_SIZE):
        self.pygame = _import_pygame()
        self.cfg = cfg
        self.mode = mode
        self.size = size
        self.scale = size[0] / VIEW_METRES
        self.window = None
        self.clock = None
        self.pygame.font.init()
        self.font = self.pygame.font.Font(None, 20)
        self.surface = self.pygame.Surface(size)

    def _to_px(self, x, y, cx, cy):
        w, h = self.size
        return (w / 2 + (x - cx) * self.scale, h / 2 - (y - cy) * self.scale)

    def status_lines(self, parts) -> list[str]:
        """The status text's ``parts`` joined by two spaces into as few lines as fit the
        frame's width with an 8 px margin each side (a part wider than that on its own
        line)."""
        room = self.size[0] - 16
        lines: list[str] = []
        for part in parts:
            joined = f"{lines[-1]}  {part}" if lines else part
            if lines and self.font.size(joined)[0] <= room:
                lines[-1] = joined
            else:
                lines.append(part)
        return lines

    def draw(self, core, i: int, info: dict):
        pg = self.pygame
        surf = self.surface
        veh = core.nominal
        X, Y, psi, u, v, r = core.y[i, :6]
        cx, cy = X, Y
        field = core.height_field(i)
        if field is None:
            surf.fill(REGOLITH)
        else:  # sampled every 2 px and scaled up
            rgb = ground_shading(field, cx, cy, VIEW_METRES, self.size[0] // 2)
            ground = pg.surfarray.make_surface(np.ascontiguousarray(rgb.transpose(1, 0, 2)))
            surf.blit(pg.transform.smoothscale(ground, self.size), (0, 0))
        # path
        n = int(core.paths.n_points[i])
        px, py = core.paths.x[i, :n], core.paths.y[i, :n]
        near = (np.abs(px - cx) < VIEW_METRES) & (np.abs(py - cy) < VIEW_METRES)
        if near.sum() >= 2:
            pts = [self._to_px(a, b, cx, cy) for a, b in zip(px[near], py[near], strict=True)]
            pg.draw.lines(surf, (60, 90, 200), False, pts, 2)
        c, s = math.cos(psi), math.sin(psi)

        def body_to_px(bx, by):
            return self._to_px(X + bx * c - by * s, Y + bx * s + by * c, cx, cy)

        half_len = 0.5 * veh.wheelbase + 0.25
        x_front, x_rear = veh.a + 0.25, -veh.b - 0.25
        half_w = 0.5 * max(veh.track) - 0.1
        corners = [(x_front, half_w), (x_front, -half_w), (x_rear, -half_w), (x_rear, half_w)]
        pg.draw.polygon(surf, (150, 150, 160), [body_to_px(*p) for p in corners])
        pg.draw.polygon(surf, (40, 40, 50), [body_to_px(*p) for p in corners], 2)
        pg.draw.line(surf, (200, 40, 40), body_to_px(0, 0), body_to_px(half_len, 0), 2)
        steer = info.get("wheel_steer", np.zeros(veh.n_wheels))
        fy = info.get("wheel_fy", np.zeros(veh.n_wheels))
        fz = info.get("wheel_fz", veh.wheel_loads())
        wheel_r, wheel_w = 0.25, 0.12
        for k in range(veh.n_wheels):
            wx, wy = veh.wheel_x[k], veh.wheel_y[k]
            d = float(np.ravel(steer)[k]) if np.size(steer) > 1 else 0.0
            cd, sd = math.cos(d), math.sin(d)
            quad = [
                (wheel_r, wheel_w),
                (wheel_r, -wheel_w),
                (-wheel_r, -wheel_w),
                (-wheel_r, wheel_w),
            ]
            pts = [body_to_px(wx + a * cd - b * sd, wy + a * sd + b * cd) for a, b in quad]
            pg.draw.polygon(surf, (30, 30, 30), pts)
            # lateral force arrow, 1 m for mu_y F_z
            scale = float(np.ravel(fy)[k]) / (veh.mu_y_max * float(np.ravel(fz)[k]))
            tip = (wx - sd * scale, wy + cd * scale)
            pg.draw.line(surf, (220, 120, 0), body_to_px(wx, wy), body_to_px(*tip), 3)
        speed = math.hypot(u, v)
        parts = (
            veh.name, self.cfg.steering, f"V {speed:.2f} m/s", f"r {r:+.2f} rad/s",
            f"e {info.get('cross_track', 0.0):+.2f} m",
        )  # fmt: skip
        line_height = self.font.get_linesize()
        lines = self.status_lines(parts)
        for k, line in enumerate(lines):
            surf.blit(self.font.render(line, True, (20, 20, 20)), (8, 8 + k * line_height))
        slope = float(core.slope[i])
        if slope != 0.0:  # the downhill arrow and its label, below the status lines
            top = 8 + len(lines) * line_height + 6
            label = self.font.render(f"down {math.degrees(slope):.0f} deg", True, (60, 30, 10))
            surf.blit(label, (self.size[0] - label.get_width() - 8, top))
            base = (self.size[0] - 40, top + line_height + 8)
            # down the local ground: -(cos phi, sin phi), phi the direction it rises towards
            # (fall cosine and sine sin phi, cos phi: straight down the frame on a plane)
            fall_cos, fall_sin = core.table[i, Rover.FALL_COS], core.table[i, Rover.FALL_SIN]
            dx, dy = -fall_sin, fall_cos  # in pixels, y down

            def arrow(along, across):
                return (base[0] + along * dx - across * dy, base[1] + along * dy + across * dx)

            pg.draw.line(surf, (120, 60, 20), arrow(0, 0), arrow(40, 0), 3)
            pg.draw.polygon(surf, (120, 60, 20), [arrow(32, -7), arrow(32, 7), arrow(45, 0)])
        frame = np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)).copy()
        if self.mode == "human":
            if self.window is None:
                pg.display.init()
                self.window = pg.display.set_mode(self.size)
                pg.display.set_caption("rover_gym")
                self.clock = pg.time.Clock()
            self.window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(round(1.0 / self.cfg.control_dt))
        return frame

    def close(self):
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
