# SPDX-License-Identifier: MIT
"""``python -m ness ARGS...``: the ``ness`` command line (``python -m ness extract ...``).

Runs the binary shipped in the package (the same build as the library) in place of this process,
so its exit status, signals (Ctrl-C: exit 130 after the current image) and output are the CLI's.
Without ``--model`` and ``$NESS_MODEL``, ness-st uses the package's copy of the shipped model.
"""
from __future__ import annotations

import os
import sys


def main(argv: list[str] | None = None) -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    binary = os.path.join(here, "bin", "ness")
    if not os.access(binary, os.X_OK):
        sys.exit(f"ness: error: the package has no command-line binary at {binary}")
    env = dict(os.environ)
    model = os.path.join(here, "models", "ness-st.safetensors")
    if not env.get("NESS_MODEL") and os.path.isfile(model):
        env["NESS_MODEL"] = model
    args = sys.argv[1:] if argv is None else argv
    os.execve(binary, ["ness", *args], env)


if __name__ == "__main__":
    main()
