"""Where the bridge's shipped files are, in a checkout and in an installed copy.

In the repository the package sits in ``sumo_scenarios/`` beside ``scenarios/``, ``networks/``
and ``baselines/``. ``pip install ./sumo_scenarios`` installs those three folders *inside* the
package (``platoon_bridge/scenarios`` …, see ``pyproject.toml``), keeping their relative layout,
so a ``.sumocfg``'s ``../../networks/…`` resolves in both.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def shipped(name: str) -> Path:
    """The shipped folder ``name`` (``scenarios``, ``networks``, ``baselines``)."""
    installed = PACKAGE / name
    return installed if installed.is_dir() else PACKAGE.parent / name


def checkout() -> Path | None:
    """The repository root when the package runs from a checkout (``Cargo.toml`` two levels up),
    else ``None`` (an installed copy)."""
    root = PACKAGE.parents[1]
    return root if (root / "Cargo.toml").is_file() and (root / "proto").is_dir() else None


def default_data_dir() -> Path:
    """``$PLATOON_DATA_DIR``, else ``../shared/data``: beside the repository in a checkout,
    relative to the working directory for an installed copy."""
    env = os.environ.get("PLATOON_DATA_DIR")
    if env:
        return Path(env)
    root = checkout()
    return (root.parent if root else Path.cwd().parent) / "shared" / "data"
