"""The viewer's side panel: the step, the learner's state, the Q heat map, the reward plot.

Draws onto any Surface; :class:`PanelLayout` says where things went, so that tests can look at
the right pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pygame

from nxtsim.ui.style import COLORS, draw_text, font

__all__ = ["PanelInfo", "PanelLayout", "draw_panel", "draw_brick_buttons"]


@dataclass
class PanelInfo:
    """What the side panel shows (any field may be missing: a reflex controller has no Q)."""

    title: str = ""
    step: int = 0
    n_steps: int | None = None
    time_ms: float = 0.0
    s: int | None = None
    a: int | None = None
    sp: int | None = None  # the state the step ended in
    r: float | None = None
    alpha: float | None = None
    strategy: str | None = None
    q: np.ndarray | None = None
    policy: Sequence[int] | None = None  # greedy action per state, 1-based
    expected: Sequence[frozenset[int]] | None = None
    state_names: Sequence[str] = ()
    action_names: Sequence[str] = ()
    reward_blocks: Sequence[float] = ()  # reward summed per 100 steps
    sensors: str = ""
    status: list[tuple[str, tuple[int, int, int]]] = field(default_factory=list)


class PanelLayout:
    """Where the panel puts things (so that tests can look at the right pixels)."""

    def __init__(self, rect: pygame.Rect, n_states: int, n_actions: int):
        self.rect = pygame.Rect(rect)
        self.n_states, self.n_actions = n_states, n_actions
        self.q_top = self.rect.y + 288
        self.label_w = 34
        exp_w = 64
        avail_w = self.rect.w - 24 - self.label_w - exp_w
        self.cell_w = int(max(12, min(46, avail_w // max(n_actions, 1))))
        self.cell_h = int(max(10, min(26, 250 // max(n_states, 1))))
        self.q_left = self.rect.x + 12 + self.label_w
        self.exp_x = self.q_left + self.cell_w * n_actions + 8
        self.q_bottom = self.q_top + self.cell_h * n_states

    def cell(self, s: int, a: int) -> pygame.Rect:
        """The heat-map cell of state ``s`` and action ``a`` (1-based)."""
        return pygame.Rect(
            self.q_left + (a - 1) * self.cell_w,
            self.q_top + (s - 1) * self.cell_h,
            self.cell_w,
            self.cell_h,
        )


def _heat(v: float) -> tuple[int, int, int]:
    """-1..1 to blue-white-red."""
    v = max(-1.0, min(1.0, v))
    if v >= 0:
        return (255, int(255 - 170 * v), int(255 - 200 * v))
    return (int(255 + 200 * v), int(255 + 120 * v), 255)


def draw_panel(surf: pygame.Surface, rect: pygame.Rect, info: PanelInfo) -> PanelLayout | None:
    """The side panel: step, time, s, a, reward, alpha, exploration choice, Q heat map, reward plot.

    Returns the layout of the Q heat map (None for a controller without one).
    """
    from nxtsim.learning.policy import action_label, state_label

    rect = pygame.Rect(rect)
    pygame.draw.rect(surf, COLORS["panel"], rect)
    x, y = rect.x + 12, rect.y + 10
    draw_text(surf, info.title, (x, y), size=24)
    y += 26
    for text, color in info.status:
        draw_text(surf, text, (x, y), color, 20)
        x += font(20).size(text)[0] + 12
    x = rect.x + 12
    y += 22
    t = info.time_ms / 1000.0
    steps = f"{info.step}" + (f" / {info.n_steps}" if info.n_steps else "")
    rows: list[tuple[str, str, tuple[int, int, int] | None]] = [
        ("step", steps, None),
        ("time", f"{int(t // 60):02d}:{t % 60:05.2f}  (simulated)", None),
    ]
    if info.s is not None:
        name = info.state_names[info.s - 1] if info.state_names else ""
        rows.append(("s", f"{state_label(info.s)}  {name}", None))
    if info.a is not None:
        name = info.action_names[info.a - 1] if info.action_names else ""
        rows.append(("a", f"{action_label(info.a)}  {name}", None))
    if info.sp is not None:
        name = info.state_names[info.sp - 1] if info.state_names else ""
        rows.append(("s'", f"{state_label(info.sp)}  {name}", None))
    if info.r is not None:
        color = COLORS["ok"] if info.r > 0 else COLORS["bad"] if info.r < 0 else None
        rows.append(("reward", f"{info.r:g}", color))
    if info.alpha is not None:
        rows.append(("alpha", f"{info.alpha:g}", None))
    if info.strategy is not None:
        rows.append(
            ("choice", info.strategy, COLORS["explore"] if info.strategy != "exploit" else None)
        )
    rows.append(("sensors", info.sensors, None))
    for label, value, color in rows:
        draw_text(surf, label, (x, y), COLORS["dim"], 19)
        draw_text(surf, value, (x + 70, y), color, 19)
        y += 20
    layout = None
    if info.q is not None:
        layout = _draw_q(surf, rect, info)
        y = layout.q_bottom + 10
    else:
        y = rect.y + 288
    _draw_rewards(
        surf,
        pygame.Rect(rect.x + 12, max(y, rect.bottom - 190), rect.w - 24, 110),
        info.reward_blocks,
    )
    return layout


def _draw_q(surf: pygame.Surface, rect: pygame.Rect, info: PanelInfo) -> PanelLayout:
    from nxtsim.learning.policy import action_label, state_label

    q = np.asarray(info.q, dtype=float)
    n_s, n_a = q.shape
    lay = PanelLayout(rect, n_s, n_a)
    small = 15 if lay.cell_h < 16 else 17
    draw_text(surf, "Q(s, a)   greedy framed", (rect.x + 12, lay.q_top - 36), COLORS["dim"], 18)
    for a in range(1, n_a + 1):
        c = lay.cell(1, a)
        draw_text(
            surf, action_label(a), (c.centerx, lay.q_top - 3), COLORS["dim"], small, "midbottom"
        )
    draw_text(surf, "expected", (lay.exp_x, lay.q_top - 3), COLORS["dim"], small, "bottomleft")
    scale = float(np.max(np.abs(q))) or 1.0
    for s in range(1, n_s + 1):
        c0 = lay.cell(s, 1)
        draw_text(surf, state_label(s), (rect.x + 12, c0.centery), COLORS["dim"], small, "midleft")
        for a in range(1, n_a + 1):
            pygame.draw.rect(surf, _heat(q[s - 1, a - 1] / scale), lay.cell(s, a))
        if info.policy is not None:
            g = int(info.policy[s - 1])
            pygame.draw.rect(surf, COLORS["greedy"], lay.cell(s, g), 3)
            if info.expected is not None:
                ok = info.expected[s - 1]
                color = COLORS["ok"] if g in ok else COLORS["bad"]
                text = "|".join(action_label(v) for v in sorted(ok))
                draw_text(surf, text, (lay.exp_x, c0.centery), color, small, "midleft")
        if info.s == s:
            pygame.draw.polygon(
                surf,
                COLORS["text"],
                [(c0.x - 3, c0.centery), (c0.x - 8, c0.y + 2), (c0.x - 8, c0.bottom - 2)],
            )
    draw_text(
        surf,
        f"blue {-scale:.3g} .. red {scale:.3g}",
        (rect.x + 12, lay.q_bottom + 2),
        COLORS["dim"],
        15,
    )
    lay.q_bottom += 14
    return lay


def _draw_rewards(surf: pygame.Surface, box: pygame.Rect, blocks: Sequence[float]) -> None:
    draw_text(surf, "reward per 100 steps", (box.x, box.y), COLORS["dim"], 18)
    plot = pygame.Rect(box.x, box.y + 18, box.w, box.h - 18)
    pygame.draw.rect(surf, (30, 32, 38), plot)
    pygame.draw.rect(surf, COLORS["dim"], plot, 1)
    if not blocks:
        return
    lo, hi = min(0.0, min(blocks)), max(1.0, max(blocks))
    n = len(blocks)

    def y_of(v: float) -> float:
        return plot.bottom - 3 - (v - lo) / (hi - lo) * (plot.h - 6)

    zero = y_of(0.0)
    pygame.draw.line(surf, COLORS["dim"], (plot.x, zero), (plot.right - 1, zero))
    w = plot.w / max(n, 10)
    pts = []
    for i, v in enumerate(blocks):
        pts += [(plot.x + i * w, y_of(v)), (plot.x + (i + 1) * w, y_of(v))]
    pygame.draw.lines(surf, COLORS["plot"], False, pts, 2)
    draw_text(surf, f"{hi:g}", (plot.x + 3, plot.y + 2), COLORS["dim"], 14)
    draw_text(surf, f"{blocks[-1]:g}", (plot.right - 3, plot.y + 2), COLORS["plot"], 16, "topright")


def draw_brick_buttons(surf: pygame.Surface, box: pygame.Rect) -> None:
    """The brick's three buttons as a legend: left = step, orange = exploit, right = save+stop."""
    y = box.y + 16
    x = box.x
    pygame.draw.polygon(surf, COLORS["dim"], [(x, y), (x + 14, y - 9), (x + 14, y + 9)])
    draw_text(surf, "n step", (x + 18, y), COLORS["dim"], 17, "midleft")
    x += 88
    pygame.draw.rect(surf, COLORS["explore"], (x, y - 9, 18, 18), border_radius=3)
    draw_text(surf, "e exploit", (x + 22, y), COLORS["dim"], 17, "midleft")
    x += 104
    pygame.draw.polygon(surf, COLORS["dim"], [(x + 14, y), (x, y - 9), (x, y + 9)])
    draw_text(surf, "s save+stop", (x + 18, y), COLORS["dim"], 17, "midleft")
