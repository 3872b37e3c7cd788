"""The one base class of the user's mistakes (imports nothing of the package).

A :class:`UsageError` is a problem with what the user asked for — a bad file,
an impossible option, a run directory that is not one. The command line
catches it once and prints one line on stderr with exit status
:attr:`UsageError.exit_status` (2), no traceback.

A library error names the *setting* it is about (a dataclass field, dotted
from the object that was checked: ``num_envs``, ``task.rewards.restrike``),
never a command-line flag: the CLI maps the setting to its flag when it
prints, an experiment spec to its key.
"""

from __future__ import annotations

from collections.abc import Callable


class UsageError(Exception):
    """A problem with the user's input: one line, exit status 2.

    ``setting``: the field the problem is about (None: the message says it all).
    The message then is what is wrong with it, e.g. ``"must be >= 1"``.
    """

    exit_status = 2

    def __init__(self, problem: str, setting: str | None = None):
        super().__init__(problem)
        self.problem = problem
        self.setting = setting

    def within(self, prefix: str) -> UsageError:
        """This error with its setting seen from the object that holds it (``num_envs`` → ``task.num_envs``)."""
        if self.setting is not None:
            self.setting = f"{prefix}.{self.setting}"
        return self

    def describe(self, name: Callable[[str], str] = str) -> str:
        """The one line to show, the setting spelled by ``name`` (a flag, a spec key)."""
        if self.setting is None:
            return self.problem
        return f"{name(self.setting)} {self.problem}"

    def __str__(self) -> str:
        return self.describe()
