"""The project's command lines: argparse, with every mistake on one line.

argparse prints its whole usage (8 lines for ``cher_sweep.run``) before an error. Here an unknown or
malformed flag is one line, exit 2: the mistake, a did-you-mean for a near miss among the command's own
flags, and where the full list is (``--help``). Abbreviated flags are refused (``allow_abbrev=False``):
``--seed 5`` must not run as ``--seeds 5``. Stdlib only, so analysis' commands use it too.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
from pathlib import Path
from typing import NoReturn


class ArgumentParser(argparse.ArgumentParser):
    def __init__(self, *args, **kw):
        kw.setdefault("allow_abbrev", False)
        super().__init__(*args, **kw)

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {self.prog}: {message}{self._hint(message)}; {self.prog} --help lists its flags\n")
        sys.exit(2)

    def _hint(self, message: str) -> str:
        """"; did you mean --seeds?" for the first unknown flag close to one of this command's."""
        if not message.startswith("unrecognized arguments:"):
            return ""
        flags = [s[2:] for a in self._actions for s in a.option_strings if s.startswith("--")]
        for word in re.findall(r"(?<!\S)--?([\w-]+)", message.split(":", 1)[1]):
            # compared without the dashes, which every flag shares
            close = difflib.get_close_matches(word.split("=", 1)[0], flags, n=1, cutoff=0.6)
            if close:
                return f"; did you mean --{close[0]}?"
        return ""


def unwritable(folder: str | os.PathLike) -> str | None:
    """Why an output ``folder`` cannot be made or written ("not a folder", "… is not a folder", "… is not
    writable"), checked without creating anything, so that a command refused later leaves no empty folder;
    None: it can. A command checks it before its long part, and names the flag."""
    out = Path(folder)
    if out.exists():
        if not out.is_dir():
            return "not a folder"
        return None if os.access(out, os.W_OK | os.X_OK) else "not writable"
    parent = next(p for p in out.absolute().parents if p.exists())
    if not parent.is_dir():
        return f"{parent} is not a folder"
    return None if os.access(parent, os.W_OK | os.X_OK) else f"cannot create it ({parent} is not writable)"


def folder_refusal(flag: str, folder: str | os.PathLike) -> str | None:
    """The one line every command refuses an output folder ``flag`` with ("--out X: not a folder; allowed:
    …"), or None where ``unwritable`` finds nothing wrong."""
    why = unwritable(folder)
    return None if why is None else f"{flag} {folder}: {why}; allowed: a folder this user can create or write"
