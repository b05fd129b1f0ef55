"""A throw-away single-node Ray cluster (``ray start --head --block``) for tests and benchmarks
(a leading underscore: Hydra's plugin scan skips the module).

``--block`` keeps the head process (and the GCS, raylet and workers it spawns, in its own process
group) a child of the caller, so ``stop`` ends exactly the processes it started, never other Ray
clusters on the machine (``ray stop`` would end all of them).

Ray ≥ 2.5x enables token authentication and reads the token from ``~/.ray/auth_token``, which a
fresh machine (CI) does not have: the head gets a fresh random token through ``RAY_AUTH_TOKEN``,
and ``LocalHead.client_env`` carries it for the drivers that connect (never written to disk).
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class LocalHead:
    """A running head: ``address`` (``127.0.0.1:<port>``), its ``temp_dir`` (sessions, logs) and
    ``client_env``, the environment a driver needs to connect (its authentication token)."""

    address: str
    temp_dir: Path
    process: subprocess.Popen[bytes]
    client_env: dict[str, str]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ray_cli() -> Path:
    """The ``ray`` command of this interpreter's environment."""
    return Path(sys.executable).with_name("ray")


@contextmanager
def local_head(num_cpus: int, start_timeout_s: float = 90.0) -> Iterator[LocalHead]:
    """Start a head with ``num_cpus`` CPUs on a free port in a fresh temp dir; stop it on exit."""
    temp = Path(tempfile.mkdtemp(prefix="lrt", dir="/tmp"))  # short: Ray's socket paths are limited
    log_path = temp / "head.log"
    port = _free_port()
    client_env = {"RAY_AUTH_TOKEN": secrets.token_hex(32)}  # the format of `ray get-auth-token --generate`
    env = {**{k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_AUTH_TOKEN_PATH")}, **client_env}
    with log_path.open("wb") as log:
        head = subprocess.Popen(
            [str(ray_cli()), "start", "--head", "--block", f"--port={port}",
             f"--num-cpus={num_cpus}", "--include-dashboard=false", "--disable-usage-stats",
             f"--temp-dir={temp}"],
            cwd=temp, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
    try:
        deadline = time.monotonic() + start_timeout_s
        while "Ray runtime started" not in log_path.read_text(errors="replace"):
            if head.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"ray start failed ({log_path}):\n"
                                   f"{log_path.read_text(errors='replace')[-3000:]}")
            time.sleep(0.2)
        yield LocalHead(f"127.0.0.1:{port}", temp, head, client_env)
    finally:
        stop(head)
        shutil.rmtree(temp, ignore_errors=True)


def stop(head: subprocess.Popen[bytes], grace_s: float = 2.0) -> None:
    """SIGTERM to the head's process group, SIGKILL after ``grace_s``."""
    if head.poll() is not None:
        return
    try:
        os.killpg(head.pid, signal.SIGTERM)
        head.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        os.killpg(head.pid, signal.SIGKILL)
        head.wait(timeout=10)
    except ProcessLookupError:
        pass
