import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"


@pytest.fixture
def shared_data():
    """Path to ../shared/data (the real recordings)."""
    if not SHARED.exists():
        pytest.fail(f"shared data not found at {SHARED}")
    return SHARED


def _peers_required():
    return os.environ.get("FRUITCLOUD_REQUIRE_PEERS", "0") not in ("", "0")


@pytest.fixture(scope="session")
def fruitcloud_bin():
    """The `fruitcloud` binary: $FRUITCLOUD_BIN, else the newest of the cargo target dirs' release
    and debug builds (scripts/test.sh builds it in `cargo test` before pytest runs), else PATH.
    Skips when absent, unless FRUITCLOUD_REQUIRE_PEERS=1 (CI), where it fails."""
    env = os.environ.get("FRUITCLOUD_BIN")
    if env:
        if not os.path.isfile(env):
            pytest.fail(f"FRUITCLOUD_BIN={env} is not a file")
        return env
    targets = [ROOT / "target"]
    if os.environ.get("CARGO_TARGET_DIR"):
        targets.insert(0, pathlib.Path(os.environ["CARGO_TARGET_DIR"]))
    found = [t / p / "fruitcloud" for t in targets for p in ("release", "debug")]
    found = [p for p in found if p.is_file()]
    if found:
        return str(max(found, key=lambda p: p.stat().st_mtime))
    which = shutil.which("fruitcloud")
    if which:
        return which
    msg = "fruitcloud binary not found (build it with `cargo build -p fruitcloud` or set FRUITCLOUD_BIN)"
    if _peers_required():
        pytest.fail(msg)
    pytest.skip(msg)
