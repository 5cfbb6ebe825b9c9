"""Errors the workbench reports to the user (no traceback).

`UserError` is a problem in the user's input: a design file, a `--set` override, a DXF drawing or a
command-line option.  The CLI prints ``str(error)`` and exits with ``error.exit_code``.  Its message names
the file, the key (dotted path) and the line, and says what to do.

`SimulationError` is a run that went wrong at run time (particles blew up, a capacity overflowed); its
message says which setting to change.
"""

from __future__ import annotations

import difflib
import re

__all__ = ["UserError", "SimulationError", "clip", "did_you_mean"]

VALUE_LIMIT = 200  # characters of one echoed value (a run of text without spaces) kept in a message
LINE_LIMIT = 1000  # characters of one message line kept (its start and its end, where the advice is)
PROBLEM_LIMIT = 30  # problems listed; the rest are counted
_LONG_WORD = re.compile(r"[^\s'\",;()\[\]{}]{%d,}" % (VALUE_LIMIT + 1))  # a value, without quotes or commas


def clip(text: str, limit: int = VALUE_LIMIT) -> str:
    """``text``, or its first ``limit`` characters and how long it was: a value echoed in a message."""
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text)} characters)"


def did_you_mean(word: object, options: list[str] | tuple[str, ...]) -> str:
    """`` did you mean 'x'?`` for the closest option, or an empty string."""
    close = difflib.get_close_matches(str(word), list(options), n=1, cutoff=0.6)
    return f" did you mean {close[0]!r}?" if close else ""


def _clip_line(line: str) -> str:
    line = _LONG_WORD.sub(lambda match: clip(match.group()), line)
    if len(line) <= LINE_LIMIT:
        return line
    head, tail = LINE_LIMIT * 2 // 3, LINE_LIMIT // 3
    return f"{line[:head]} … ({len(line)} characters) … {line[-tail:]}"


class UserError(Exception):
    """A problem in the user's input. CLI prints str(e) (no traceback) and exits with code 2.

    ``message`` is the headline; ``file`` (optional) is prefixed as ``"file: message"``; ``problems``
    (optional) are listed one per line below the headline, e.g.
    ``"  - part.parameters.wheel_diameter (line 7): must be at least 20 mm, got 5 mm"``.
    Values longer than `VALUE_LIMIT` characters are shown clipped, with their length.
    """

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, problems: list[str] | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.problems = list(problems or [])
        super().__init__(self._format())

    def _format(self) -> str:
        head = f"{self.file}: {self.message}" if self.file else self.message
        lines = [head] + [f"  - {problem}" for problem in self.problems[:PROBLEM_LIMIT]]
        if len(self.problems) > PROBLEM_LIMIT:
            lines.append(f"  ... and {len(self.problems) - PROBLEM_LIMIT} more problems")
        # echoed values (a 17 MB --set value, a huge key) are clipped, so a message stays readable
        return "\n".join(_clip_line(line) for text in lines for line in text.split("\n"))

    def __str__(self) -> str:
        return self._format()


class SimulationError(Exception):
    """A run that failed at run time (blow-up, capacity overflow). CLI exits with code 3.

    The message must say what to change (e.g. "reduce run.dt_fraction" or
    "raise run.capacity.contacts_per_particle").
    """

    exit_code = 3

    def __init__(self, message: str, *, time: float | None = None, step: int | None = None):
        self.message = message
        self.time = time
        self.step = step
        super().__init__(self._format())

    def _format(self) -> str:
        where = []
        if self.step is not None:
            where.append(f"step {self.step}")
        if self.time is not None:
            where.append(f"t = {self.time:.6g} s")
        prefix = f"simulation failed at {', '.join(where)}: " if where else "simulation failed: "
        return prefix + self.message

    def __str__(self) -> str:
        return self._format()
