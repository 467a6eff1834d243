"""Cached virtualenvs for the peer harnesses (standard library only, so it runs before numpy exists)."""

import os
import subprocess
import sys


def ensure_venv(packages, name):
    """Re-executes the calling script inside a cached virtualenv that has `packages` (installed from PyPI once).

    The venv lives in $BEDDING_PEERS_VENV or ~/.cache/bedding/peers-venv-NAME; nothing is written to the repository.
    """
    if os.environ.get("BEDDING_PEERS_IN_VENV") == name:
        return
    root = os.environ.get("BEDDING_PEERS_VENV") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "bedding", "peers-venv-" + name
    )
    python = os.path.join(root, "bin", "python")
    stamp = os.path.join(root, ".bedding-installed-" + "-".join(packages).replace("=", "_"))
    if not os.path.exists(stamp):
        print(f"[{name}] creating {root} and installing {' '.join(packages)} from PyPI (once)", file=sys.stderr)
        subprocess.check_call([sys.executable, "-m", "venv", root])
        subprocess.check_call([python, "-m", "pip", "install", "-q", "--only-binary=:all:", *packages])
        open(stamp, "w").close()
    env = dict(os.environ, BEDDING_PEERS_IN_VENV=name)
    os.execve(python, [python, *sys.argv], env)
