"""The robot drawn to scale: wheel, body and torque arrow on a matplotlib axes, and a frame as
an RGB array without a display (an Agg canvas), for environments and animations.

The body is drawn as a rod from the axle to its centre of mass (length l) and on to twice
that, pitched by theta from the vertical (+ forward, as in :mod:`twr.plants.model`); the wheel has
radius r and a spoke that turns with the wheel angle x / r.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from twr.params import RobotParams, finite_real, real_array
from twr.plants.model import THETA, X

__all__ = ["RobotArtist", "draw_robot", "robot_extent", "render_rgb"]


def robot_extent(params: RobotParams) -> float:
    """Half-width and height of the view that holds the robot at any pitch, m."""
    return 2.0 * params.l + 2.0 * params.r


class RobotArtist:
    """The robot's artists on an axes, created once and moved by :meth:`update` (cheap enough
    for every frame of an animation).

    Parameters
    ----------
    ax : matplotlib Axes
    params : RobotParams
        Sets the wheel radius r and the body length (axle to centre of mass) l, m.
    follow : bool
        Keep the view centred on the robot (True) or fixed at x = 0.
    """

    def __init__(self, ax, params: RobotParams, *, follow: bool = True) -> None:
        self.ax, self.params, self.follow = ax, params, follow
        self.span = robot_extent(params)
        ax.set_aspect("equal")
        ax.set_ylim(-0.05 * self.span, 1.1 * self.span)
        ax.set_xlim(-self.span, self.span)
        ax.axhline(0.0, color="0.4", lw=1)
        self.wheel = ax.add_patch(Circle((0.0, params.r), params.r, fill=False, lw=2, color="0.15"))
        (self.spoke,) = ax.plot([], [], color="0.15", lw=1)
        (self.body,) = ax.plot([], [], color="tab:blue", lw=6, solid_capstyle="round")
        (self.mass,) = ax.plot([], [], "o", color="tab:orange", ms=8)
        self.label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=9)

    def update(self, state, torque: float | None = None) -> list:
        """Move the artists to ``state`` (m, m/s, rad, rad/s); label the torque (N m)."""
        x, theta, r, l = float(state[X]), float(state[THETA]), self.params.r, self.params.l
        self.wheel.center = (x, r)
        phi = x / r  # rolling without slip
        self.spoke.set_data([x, x + r * math.sin(phi)], [r, r + r * math.cos(phi)])
        self.body.set_data([x, x + 2 * l * math.sin(theta)], [r, r + 2 * l * math.cos(theta)])
        self.mass.set_data([x + l * math.sin(theta)], [r + l * math.cos(theta)])
        if self.follow:
            self.ax.set_xlim(x - self.span, x + self.span)
        shown = torque is not None and np.isfinite(torque)
        self.label.set_text(f"T = {torque:+.1f} N m" if shown else "")
        return [self.wheel, self.spoke, self.body, self.mass, self.label]


def draw_robot(ax, params: RobotParams, state, torque: float | None = None) -> RobotArtist:
    """Draw the robot at ``state`` (m, m/s, rad, rad/s) on ``ax``, to scale, in a view
    centred on it; returns the :class:`RobotArtist` (to move it later)."""
    artist = RobotArtist(ax, params)
    artist.update(state, torque)
    return artist


#: Largest side of a rendered frame, pixels.
MAX_PIXELS = 4096


def render_rgb(
    params: RobotParams, state, torque: float | None = None, *, size: tuple[int, int] = (400, 300)
) -> np.ndarray:
    """One frame of the robot as an (height, width, 3) uint8 array (Agg, no display)."""
    state = real_array(state, "state")
    if state.shape != (4,):
        raise ValueError(f"state must have shape (4,); got {state.shape}")
    if torque is not None:
        torque = finite_real(torque, "torque", "N m")
    size = real_array(size, "size")
    if size.shape != (2,) or not np.all((size >= 1) & (size <= MAX_PIXELS) & (size % 1 == 0)):
        raise ValueError(f"size must be 2 whole numbers of pixels in [1, {MAX_PIXELS}]; got {size}")
    size = (int(size[0]), int(size[1]))
    dpi = 100
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.08, 0.08, 0.88, 0.8))
    draw_robot(ax, params, state, torque)
    ax.set_xlabel("x (m)")
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
