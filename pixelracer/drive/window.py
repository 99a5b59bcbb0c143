"""The `pixelracer drive` window (pygame-ce): the ego camera, scaled up, and a HUD bar below it.

    display = PygameDisplay(track, condition, view=256, scale=2)
    display.show(session, session.hud())        # one picture
    events = display.poll(); display.commands(events)   # {'pause', 'restart', 'quit', 'screenshot'}

`require_pygame()` and `check_display()` say what to install or set up when pygame or a display is
missing (one line each). With `SDL_VIDEODRIVER=dummy` (`pixelracer drive --headless`) the window
exists only in memory: the tests and the documentation's screenshot draw it that way.
"""
from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np

from .inputs import command_for_key
from .session import HudState, lap_text

INSTALL_HINT = ("pixelracer drive needs pygame-ce for its window and input: pip install 'pixelracer[drive]' "
                "(or: pip install pygame-ce)")
NO_DISPLAY_HINT = ("pixelracer drive: no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset): run it "
                   "in a desktop session, or under a virtual X server (apt-get install xvfb; xvfb-run pixelracer drive "
                   "...), or without a window with --headless (SDL_VIDEODRIVER=dummy) and a scripted input such as "
                   "--input autopilot")

GREEN, RED, YELLOW, WHITE, GREY = (80, 220, 110), (240, 80, 70), (240, 200, 60), (235, 235, 235), (150, 150, 150)
BAR = (18, 20, 24)


def require_pygame() -> Any:
    """The pygame module (pygame-ce), or a ValueError saying how to install it."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")   # no banner on stdout (--json)
    try:
        import pygame
    except ImportError:
        raise ValueError(INSTALL_HINT) from None
    return pygame


def check_display(headless: bool = False) -> None:
    """Set SDL's dummy video driver for a headless run; otherwise make sure there is a display to open
    a window on (Linux: DISPLAY or WAYLAND_DISPLAY), or raise ValueError saying what to do."""
    if headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
        return
    if os.environ.get("SDL_VIDEODRIVER"):
        return
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ValueError(NO_DISPLAY_HINT)


class PygameDisplay:
    """A window of the ego view (rendered at `view` pixels, shown `scale` times larger) and the HUD."""

    def __init__(self, track: Any, condition: str, view: int = 256, scale: int = 2, title: str = "pixelracer",
                 mirror: str = "on"):
        from ..render import Renderer
        pg = require_pygame()
        self.pg = pg
        if not 64 <= int(view) <= 1024:
            raise ValueError(f"--view must lie in [64, 1024] pixels, got {view}")
        if not 1 <= int(scale) <= 8:
            raise ValueError(f"--scale must lie in [1, 8], got {scale}")
        self.renderer = Renderer(track, condition=condition, size=int(view), mirror=mirror)
        self.side = int(view) * int(scale)
        pg.font.init()
        size = max(14, self.side // 26)
        self.big = pg.font.Font(None, int(size * 1.9))
        self.font = pg.font.Font(None, size)
        self.small = pg.font.Font(None, max(12, int(size * 0.85)))
        pad = max(6, self.side // 80)
        self.bar_h = self.big.get_height() + 2 * self.font.get_height() + self.small.get_height() + 3 * pad
        try:
            pg.display.init()
            self.screen = pg.display.set_mode((self.side, self.side + self.bar_h))
        except pg.error as exc:
            raise ValueError(f"pixelracer drive: could not open a window ({exc}); "
                             f"{NO_DISPLAY_HINT.split(': ', 1)[1]}") from None
        pg.display.set_caption(title)

    # ---- events ----
    def poll(self) -> list[Any]:
        """The window's pending events."""
        return self.pg.event.get()

    def commands(self, events: list[Any]) -> set[str]:
        """Commands among the events: the window's close button, P, R, Esc/Q, F12."""
        pg = self.pg
        out: set[str] = set()
        for e in events:
            if e.type == pg.QUIT:
                out.add("quit")
            elif e.type == pg.KEYDOWN:
                cmd = command_for_key(pg.key.name(e.key))
                if cmd:
                    out.add(cmd)
        return out

    # ---- drawing ----
    def show(self, session: Any, hud: HudState) -> None:
        """Draw the ego view of the session's car and the HUD, and flip."""
        frame = self.renderer.render(*session.world.pose())[0]
        self.draw_frame(frame)
        self.draw_hud(hud)
        self.pg.display.flip()

    def draw_frame(self, frame: np.ndarray) -> None:
        pg = self.pg
        surf = pg.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        if surf.get_width() != self.side:
            surf = pg.transform.scale(surf, (self.side, self.side))
        self.screen.blit(surf, (0, 0))

    def _text(self, font: Any, text: str, color: tuple, pos: tuple[int, int]) -> int:
        """Draw text at pos; returns the x just right of it."""
        img = font.render(text, True, color)
        self.screen.blit(img, pos)
        return pos[0] + img.get_width()

    def draw_hud(self, hud: HudState) -> None:
        """The bar under the view: speed, gear, lap clock and delta; lap, last and best; sectors; messages."""
        pg, side, pad = self.pg, self.side, max(6, self.side // 80)
        pg.draw.rect(self.screen, BAR, (0, side, side, self.bar_h))
        y = side + pad
        x = self._text(self.big, f"{hud.speed_kmh:3.0f} km/h", WHITE, (pad, y))
        x = self._text(self.font, f"  gear {hud.gear}   ", GREY, (x, y + self.big.get_height() // 3))
        clock = lap_text(hud.lap_time_s) if hud.lap_time_s is not None else "out-lap"
        x = self._text(self.big, clock, WHITE if hud.lap_valid else RED, (x, y))
        if hud.delta_s is not None:
            self._text(self.big, f"  {hud.delta_s:+.2f}", GREEN if hud.delta_s <= 0 else RED, (x, y))
        y += self.big.get_height() + pad // 2
        last = "-" if hud.last_lap_s is None else lap_text(hud.last_lap_s) + ("" if hud.last_valid else " (invalid)")
        self._text(self.font, f"{'lap ' + str(hud.lap) if hud.lap else 'out-lap'}   last {last}   "
                              f"best {lap_text(hud.best_lap_s)}", WHITE, (pad, y))
        y += self.font.get_height() + pad // 2
        x = pad
        for k, s in enumerate(hud.sectors_s):
            ref = hud.best_sectors_s[k] if hud.best_sectors_s and k < len(hud.best_sectors_s) else None
            color = GREY if s is None or ref is None else (GREEN if s <= ref else YELLOW)
            x = self._text(self.font, f"S{k + 1} {'-' if s is None else f'{s:.2f}'}    ", color, (x, y))
        if hud.lap_time_s is not None and not hud.lap_valid:
            self._text(self.font, "INVALID", RED, (x, y))
        y += self.font.get_height() + pad // 2
        self._text(self.small, hud.message, YELLOW, (pad, y))
        keys = self.small.render("P pause  R restart  Esc quit", True, GREY)
        if self.small.size(hud.message)[0] + keys.get_width() + 3 * pad < side:
            self.screen.blit(keys, (side - keys.get_width() - pad, y))
        if hud.paused:
            self._banner("PAUSED: P (or Start) to drive")

    def _banner(self, text: str) -> None:
        pg = self.pg
        img = self.big.render(text, True, WHITE)
        w, h = img.get_width() + 40, img.get_height() + 24
        box = pg.Surface((w, h), pg.SRCALPHA)
        box.fill((0, 0, 0, 170))
        x, y = (self.side - w) // 2, (self.side - h) // 2
        self.screen.blit(box, (x, y))
        self.screen.blit(img, (x + 20, y + 12))

    def screenshot(self, path: str) -> str:
        """Save the window as an image (PNG by the name's suffix); returns the path."""
        self.pg.image.save(self.screen, path)
        return path

    def close(self) -> None:
        self.pg.display.quit()
