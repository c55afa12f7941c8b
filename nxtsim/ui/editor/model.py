"""The edit model: the arena being edited, the selection, undo and redo, validation, saving.

No pygame here. Every finished edit is checked with :meth:`nxtsim.arena.Arena.validate`, the
loader's own rules and messages: an edit that would make the arena invalid is refused (the arena
stays as it was, :attr:`ArenaEdit.message` says why), so the arena being edited is always one the
loader accepts, and saving never puts an invalid arena over a file.

The selection is ``(kind, index)``: ``("obstacle", i)``, ``("wall", i)``, ``("floor", i)`` (a
floor marking) or ``("start", 0)``. Obstacles, walls and markings all answer the same calls
(``moved``, ``rotated``, ``resized``, ``with_corner``, ``near``, ``outline``, ``describe``), so
nothing here asks which kind of thing it holds.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nxtsim.arena.model import (
    Arena,
    Pose,
    builtin_arena_names,
    is_shipped_arena_file,
)
from nxtsim.errors import ArenaError
from nxtsim.files import looks_like_path

__all__ = [
    "ArenaEdit",
    "ITEM_LISTS",
    "Selection",
    "rounded_cm",
    "START_PICK_CM",
    "NDIGITS",
    "open_for_editing",
    "save_problem",
]

Selection = tuple[str, int]
#: the selection kinds that are list items, and the Arena attribute holding each list
ITEM_LISTS = {"wall": "walls", "obstacle": "obstacles", "floor": "floor"}
START_PICK_CM = 6.0  # a click this close to the start pose picks it
NDIGITS = 4  # cm values are rounded to 0.01 mm, so that the TOML stays readable


def rounded_cm(v: float) -> float:
    """A cm value rounded to :data:`NDIGITS` places (never ``-0.0``)."""
    return round(float(v), NDIGITS) + 0.0


def save_problem(target: Path, opened: Path | None, force: bool = False) -> str | None:
    """Why the editor must not save to ``target`` (None: it may).

    A shipped arena is never overwritten; nor, without ``force``, is an existing file other than
    the one that was opened (``opened`` None: a built-in or a new arena, so any existing file is
    another one).
    """
    if is_shipped_arena_file(target):
        return (
            f"{target} is an arena shipped with nxtsim and is never overwritten: save a copy "
            f"elsewhere (nxtsim edit {target.stem} --out my_{target.stem}.toml, from another folder)"
        )
    same = opened is not None and target.resolve() == opened.resolve()
    if target.exists() and not same and not force:
        was = f"the file opened is {opened}" if opened is not None else "it was not opened"
        return (
            f"{target} exists and is not the file being edited ({was}): give --force to save "
            "over it, or --out another file"
        )
    return None


def open_for_editing(
    ref: str | Path | None, new: tuple[float, float] | None = None, out: str | Path | None = None
) -> tuple[Arena, Path | None, Path]:
    """The arena ``nxtsim edit`` opens, the file it was read from (None: a built-in or a new
    box) and where Ctrl+S saves.

    A built-in name opens ``./NAME.toml`` if that file exists (the copy an earlier edit saved),
    as itself; otherwise the built-in, saved as a copy ``./NAME.toml``. A path opens that file.
    """
    if new is not None:
        arena = Arena.box(*new, name=Path(out).stem if out else None)
        return arena, None, Path(out) if out else Path(f"arena_{new[0]:g}x{new[1]:g}.toml")
    text = str(ref or "A")
    builtin = {n.lower(): n for n in builtin_arena_names()}
    if text.lower() in builtin and not looks_like_path(text, ".toml"):
        copy_path = Path(f"{builtin[text.lower()]}.toml")
        if copy_path.is_file() and not is_shipped_arena_file(copy_path):
            opened: Path | None = copy_path
            arena = Arena.load(f"./{copy_path}")
        else:
            opened, arena = None, Arena.load(text)
        return arena, opened, Path(out) if out else copy_path
    arena = Arena.load(text)
    return arena, Path(text), Path(out) if out else Path(text)


def items(arena: Arena, kind: str) -> list[Any]:
    """The list of ``arena`` that selection ``kind`` indexes."""
    return getattr(arena, ITEM_LISTS[kind])


class ArenaEdit:
    """The arena being edited and everything about it that is not on the screen."""

    def __init__(
        self,
        arena: Arena,
        path: str | Path | None = None,
        grid_cm: float = 5.0,
        opened: str | Path | None = None,
        force: bool = False,
    ):
        self.arena = copy.deepcopy(arena)
        self.path = Path(path) if path is not None else None
        #: the file the arena was read from (None: a built-in or a new one); saving over any other
        #: existing file needs ``force``
        self.opened = Path(opened) if opened is not None else None
        self.force = force
        self.grid_cm = float(grid_cm)
        self.snap = True
        self.selection: Selection | None = None
        self.undo_stack: list[Arena] = []
        self.redo_stack: list[Arena] = []
        self.message = "h: help"
        self.live_error: str | None = None  # the loader's message while an edit is in progress
        self.dirty = False
        self.before: Arena | None = None  # the arena as it was when the edit in progress began
        self.validate_live()

    # ------------------------------------------------------------------ grid
    def snapped(self, p: tuple[float, float]) -> tuple[float, float]:
        """``p`` on the grid (when snapping is on), cm."""
        if not self.snap:
            return (rounded_cm(p[0]), rounded_cm(p[1]))
        g = self.grid_cm
        return (rounded_cm(round(p[0] / g) * g), rounded_cm(round(p[1] / g) * g))

    # ------------------------------------------------------------------ edits
    def begin(self) -> None:
        """Start an edit that :meth:`commit` keeps or refuses."""
        self.before = copy.deepcopy(self.arena)

    def commit(self, what: str) -> bool:
        """Keep the edit begun with :meth:`begin` if the loader accepts the arena; else undo it."""
        before, self.before = self.before, None
        try:
            self.arena.validate()
        except ArenaError as exc:
            if before is not None:
                self.arena = before
            self.message = f"refused: {exc}"
            self.live_error = None
            if self.selection is not None and not self.selection_exists():
                self.selection = None
            return False
        if before is not None:
            self.undo_stack.append(before)
            self.redo_stack.clear()
        self.message = what
        self.live_error = None
        self.dirty = True
        return True

    def selection_exists(self) -> bool:
        """True if the selection names something the arena still has."""
        if self.selection is None:
            return False
        kind, i = self.selection
        return kind == "start" or i < len(items(self.arena, kind))

    def selected(self) -> Any:
        """The selected wall, obstacle or marking (None for none or the start pose)."""
        if self.selection is None or self.selection[0] == "start" or not self.selection_exists():
            return None
        kind, i = self.selection
        return items(self.arena, kind)[i]

    def validate_live(self) -> None:
        """Note the loader's verdict on the arena as it is now (during a drag)."""
        try:
            self.arena.validate()
            self.live_error = None
        except ArenaError as exc:
            self.live_error = str(exc)

    def validate_with(self, kind: str, item: Any) -> None:
        """Note the loader's verdict on the arena with ``item`` added to the ``kind`` list (while
        it is being drawn), leaving the arena as it is."""
        trial = copy.deepcopy(self.arena)
        items(trial, kind).append(item)
        try:
            trial.validate()
            self.live_error = None
        except ArenaError as exc:
            self.live_error = str(exc)

    def apply(self, what: str, change: Callable[[Arena], None]) -> bool:
        """Apply ``change(arena)`` as one undoable edit; refused if the loader rejects the result."""
        self.begin()
        change(self.arena)
        return self.commit(what)

    def add(self, kind: str, item: Any, what: str) -> bool:
        """Add ``item`` to the ``kind`` list as one edit, and select it."""
        if not self.apply(what, lambda a: items(a, kind).append(item)):
            return False
        self.selection = (kind, len(items(self.arena, kind)) - 1)
        return True

    def undo(self) -> None:
        """Take back the last edit."""
        self._swap(self.undo_stack, self.redo_stack, "undone", "nothing to undo")

    def redo(self) -> None:
        """Do again what was undone."""
        self._swap(self.redo_stack, self.undo_stack, "redone", "nothing to redo")

    def _swap(self, source: list[Arena], sink: list[Arena], done: str, empty: str) -> None:
        if not source:
            self.message = empty
            return
        sink.append(copy.deepcopy(self.arena))
        self.arena = source.pop()
        self.selection = self.selection if self.selection_exists() else None
        self.message = done
        self.dirty = True

    def save(self, path: str | Path | None = None) -> bool:
        """Write the arena as TOML; refused (False, file untouched) unless the loader accepts it."""
        target = Path(path) if path is not None else self.path
        if target is None:
            target = Path(f"{self.arena.name.replace(' ', '_')}.toml")
        try:
            self.arena.validate()
        except ArenaError as exc:
            self.message = f"not saved: {exc}"
            return False
        problem = save_problem(target, self.opened, self.force)
        if problem is not None:
            self.message = f"not saved: {problem}"
            return False
        try:
            self.arena.save(target)
        except OSError as exc:
            self.message = f"not saved: {target}: {exc}"
            return False
        self.path = self.opened = target  # from now on the file being edited
        self.dirty = False
        self.message = f"saved {target}"
        return True

    # ------------------------------------------------------------------ the selection
    def delete_selection(self) -> None:
        """Remove the selected obstacle, wall or marking."""
        if self.selection is None or self.selection[0] == "start":
            self.message = (
                "select an obstacle, a wall or a marking to delete (the start pose stays)"
            )
            return
        kind, i = self.selection
        if self.apply(f"deleted {kind} {i}", lambda a: items(a, kind).pop(i)):
            self.selection = None

    def rotate_selection(self, deg: float) -> None:
        """Turn the selection by ``deg`` degrees counter-clockwise about its centre."""
        if self.selection is None:
            return
        kind, i = self.selection

        def change(a: Arena) -> None:
            if kind == "start":
                a.start.heading = rounded_cm((a.start.heading + deg) % 360.0)
            else:
                items(a, kind)[i] = items(a, kind)[i].rotated(deg).rounded(NDIGITS)

        self.apply(f"rotated {kind} by {deg:g} degrees", change)

    def move_selection(self, dx: float, dy: float) -> None:
        """Shift the selection by (dx, dy) cm."""
        if self.selection is None:
            return
        kind, i = self.selection
        self.begin()
        self.move_item(kind, i, dx, dy)
        self.commit(f"moved {kind}")

    def move_item(self, kind: str, i: int, dx: float, dy: float) -> None:
        """Put item (kind, i) where it was when the edit began, shifted by (dx, dy) cm."""
        orig = self.before if self.before is not None else self.arena
        if kind == "start":
            s = orig.start
            self.arena.start = Pose(rounded_cm(s.x + dx), rounded_cm(s.y + dy), s.heading)
        else:
            items(self.arena, kind)[i] = items(orig, kind)[i].moved(dx, dy).rounded(NDIGITS)

    def resize_selection(self, dw: float, dh: float) -> None:
        """Grow a selected box by (dw, dh) cm (a strip of tape: its width by dw)."""
        item = self.selected()
        if item is None:
            return
        grown = item.resized(dw, dh)
        if grown is None:
            self.message = "only boxes and tape are resized: redraw anything else to reshape it"
            return
        kind, i = self.selection  # type: ignore[misc]
        self.apply(
            f"resized {kind} {i}", lambda a: items(a, kind).__setitem__(i, grown.rounded(NDIGITS))
        )

    # ------------------------------------------------------------------ picking
    def pick(self, p: tuple[float, float], tol_cm: float) -> Selection | None:
        """What lies under ``p``: the start pose, then the topmost wall, obstacle, marking."""
        s = self.arena.start
        if math.hypot(p[0] - s.x, p[1] - s.y) <= START_PICK_CM:
            return ("start", 0)
        for kind in ("wall", "obstacle", "floor"):
            things = items(self.arena, kind)
            for i in range(len(things) - 1, -1, -1):
                if things[i].near(p, tol_cm):
                    return (kind, i)
        return None
