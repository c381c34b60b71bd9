"""Start and stop a private single-node SLURM cluster (munged, slurmctld, slurmd) for tests.

Everything the cluster writes (configuration, munge key and socket, state, spool, logs, pid
files) lives under one root directory. Client commands find the cluster through the
``SLURM_CONF`` environment variable (see :attr:`SlurmCluster.env`). The one path outside the
root is the symlink ``/run/slurm/conf -> <root>/conf``: snakemake-executor-plugin-slurm's job
step removes every ``SLURM_*`` variable before its nested ``srun``, and ``srun`` then looks for
``/etc/slurm/slurm.conf`` and next ``/run/slurm/conf/slurm.conf``. The symlink is removed again
by :func:`stop`; ``/etc/slurm`` is never written.

Only the standard library is used, so the module also works as a script::

    python3 tests/slurm/harness.py start /tmp/slurm   # prints "export SLURM_CONF=..."
    python3 tests/slurm/harness.py stop /tmp/slurm

Needs root (slurmd runs jobs as the submitting user) and, when SLURM is not installed yet,
``apt-get`` with the Debian packages listed in ``envs/apt-slurm.txt``. One harness cluster per
machine at a time: starting a cluster stops every daemon an earlier harness run left behind.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import string
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
APT_LIST = REPO_ROOT / "envs" / "apt-slurm.txt"
CONF_TEMPLATE = HERE / "slurm.conf.in"
RUN_CONF_LINK = Path("/run/slurm/conf")
SYSTEM_CONF = Path("/etc/slurm/slurm.conf")
MARKER = "TALKINGHEAD_SLURM_HARNESS"  # set in the daemons' environment: names their root
STATE_FILE = "harness.json"
DAEMONS = ("munged", "slurmctld", "slurmd")
BINARIES = (
    "munged",
    "munge",
    "slurmctld",
    "slurmd",
    "sinfo",
    "sbatch",
    "squeue",
    "scancel",
    "srun",
)
SEARCH_PATH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/usr/bin", "/sbin"])


class SlurmUnavailable(RuntimeError):
    """This machine cannot install or start SLURM; the message says why (tests skip on it)."""


@dataclass
class SlurmCluster:
    """A running private cluster.

    ``env`` is ``os.environ`` plus ``SLURM_CONF``: pass it to every SLURM client and to
    Snakemake. ``partition`` is the default partition, ``other_partition`` a second one on the
    same node. ``startup_s`` is the time from the first daemon start to an idle node.
    """

    root: Path
    conf: Path
    node: str
    partition: str
    other_partition: str
    cpus: int
    memory_mb: int
    startup_s: float
    env: dict[str, str] = field(repr=False)

    def run(self, *args: str, timeout: float = 30) -> str:
        """Run a SLURM client command against this cluster and return its stdout."""
        return subprocess.run(
            [which(args[0]), *args[1:]],
            env=self.env,
            check=True,
            capture_output=True,
            text=True,
            timeout=timeout,
        ).stdout


def which(name: str) -> str:
    """Absolute path of a SLURM/munge binary (also searching /usr/sbin); raise if absent."""
    found = shutil.which(name, path=SEARCH_PATH)
    if found is None:
        raise SlurmUnavailable(f"{name} not found on PATH or in /usr/sbin")
    return found


def apt_packages(path: Path = APT_LIST) -> list[str]:
    """Debian packages the harness needs, one per line in envs/apt-slurm.txt."""
    lines = [line.split("#", 1)[0].strip() for line in path.read_text().splitlines()]
    return [line for line in lines if line]


def missing_binaries() -> list[str]:
    return [name for name in BINARIES if shutil.which(name, path=SEARCH_PATH) is None]


def ensure_installed(timeout: float = 900) -> None:
    """Install the SLURM packages with apt-get when a binary is missing.

    Raises SlurmUnavailable when apt-get/dpkg is absent, the process is not root, or the
    installation fails.
    """
    missing = missing_binaries()
    if not missing:
        return
    if os.geteuid() != 0:
        raise SlurmUnavailable(f"SLURM binaries missing ({', '.join(missing)}) and not root")
    if (
        shutil.which("apt-get", path=SEARCH_PATH) is None
        or shutil.which("dpkg", path=SEARCH_PATH) is None
    ):
        raise SlurmUnavailable(f"SLURM binaries missing ({', '.join(missing)}) and no apt-get/dpkg")
    packages = apt_packages()
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    install = ["apt-get", "install", "-y", "--no-install-recommends", *packages]
    log = []
    for attempt in ("install", "update+install"):
        try:
            if attempt == "update+install":
                log.append(_run_logged(["apt-get", "update"], env, timeout))
            log.append(_run_logged(install, env, timeout))
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as err:
            log.append(f"{attempt} failed: {err}")
            continue
        if not missing_binaries():
            return
    tail = "\n".join(log)[-2000:]
    raise SlurmUnavailable(f"apt-get could not install {' '.join(packages)}:\n{tail}")


def _run_logged(cmd: list[str], env: dict[str, str], timeout: float) -> str:
    done = subprocess.run(
        cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    if done.returncode != 0:
        raise subprocess.CalledProcessError(done.returncode, cmd, done.stdout, done.stderr)
    return (done.stdout + done.stderr)[-1000:]


# ---------------------------------------------------------------------------------------------
# processes


def _proc_start_time(pid: int) -> int | None:
    """Start time of a process (clock ticks since boot), or None if it is gone or a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    if fields[0] in ("Z", "X"):
        return None
    return int(fields[19])


def _marked_processes(root: Path | None = None) -> list[int]:
    """PIDs whose environment carries the harness marker (for ``root``, or any when None)."""
    wanted = None if root is None else f"{MARKER}={root}".encode()
    prefix = f"{MARKER}=".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(item == wanted if wanted else item.startswith(prefix) for item in environ):
            found.append(int(entry.name))
    return found


def _terminate(pids: list[int], grace_s: float = 10) -> None:
    """SIGTERM the processes, wait up to ``grace_s``, then SIGKILL the survivors."""
    alive = {pid: _proc_start_time(pid) for pid in pids}
    alive = {pid: start for pid, start in alive.items() if start is not None}
    for pid in alive:
        _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        _reap()
        alive = {p: s for p, s in alive.items() if _proc_start_time(p) == s}
    for pid in alive:
        _signal(pid, signal.SIGKILL)
    time.sleep(0.2)
    _reap()


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _reap() -> None:
    """Collect exited children of this process (daemons started by start())."""
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


# ---------------------------------------------------------------------------------------------
# start / stop


def stop(root: Path | str, grace_s: float = 10) -> None:
    """Stop the cluster under ``root``: cancel its jobs, kill its daemons, remove pid files.

    Safe to call when nothing runs or when the cluster never started completely.
    """
    root = Path(root).resolve()
    state_path = root / STATE_FILE
    try:
        state = json.loads(state_path.read_text())
    except (OSError, ValueError):
        state = {}  # none yet, or cut short by a crash: the marker scan below finds the daemons
    conf = root / "conf" / "slurm.conf"
    pids = set(_marked_processes(root))
    if conf.exists() and pids:
        env = dict(os.environ, SLURM_CONF=str(conf))
        try:
            jobs = subprocess.run(
                [which("squeue"), "-h", "-o", "%A"],
                env=env,
                capture_output=True,
                text=True,
                timeout=10,
                check=False,
            ).stdout.split()
            if jobs:
                subprocess.run(
                    [which("scancel"), *jobs],
                    env=env,
                    capture_output=True,
                    timeout=10,
                    check=False,
                )
        except (subprocess.TimeoutExpired, SlurmUnavailable, OSError):
            pass
    for name in DAEMONS:
        entry = state.get("pids", {}).get(name)
        if entry and _proc_start_time(entry[0]) == entry[1]:
            pids.add(entry[0])
    # slurmstepd and slurmd, then slurmctld (its slurmscriptd exits with it), then munged
    rank = {"slurmstepd": 0, "slurmd": 0, "slurmctld": 1, "slurmscriptd": 1, "munged": 2}
    ranked = {pid: rank.get(_comm(pid), 0) for pid in pids}
    for group in sorted(set(ranked.values())):
        _terminate([pid for pid, r in ranked.items() if r == group], grace_s)
    _terminate(_marked_processes(root), grace_s=2)  # anything forked meanwhile
    if RUN_CONF_LINK.is_symlink() and Path(os.readlink(RUN_CONF_LINK)) == root / "conf":
        RUN_CONF_LINK.unlink()
    for pid_file in [root / "run" / f"{name}.pid" for name in DAEMONS] + [state_path]:
        pid_file.unlink(missing_ok=True)


def _comm(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        return ""


def stop_leftovers() -> None:
    """Stop daemons of any earlier harness run (pid files lost or root deleted included)."""
    roots = set()
    for pid in _marked_processes():
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        for item in environ:
            if item.startswith(f"{MARKER}=".encode()):
                roots.add(item.split(b"=", 1)[1].decode())
    if RUN_CONF_LINK.is_symlink():
        roots.add(str(Path(os.readlink(RUN_CONF_LINK)).parent))
    for old in roots:
        stop(old, grace_s=5)
    _terminate(_marked_processes(), grace_s=2)
    if RUN_CONF_LINK.is_symlink() and not RUN_CONF_LINK.exists():
        RUN_CONF_LINK.unlink()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _node_line() -> tuple[str, str, int, int]:
    """(slurm.conf node line, node name, CPUs, RealMemory MB) from ``slurmd -C``."""
    out = subprocess.run(
        [which("slurmd"), "-C"], capture_output=True, text=True, timeout=30, check=True
    ).stdout
    line = next(line for line in out.splitlines() if line.startswith("NodeName="))
    fields = dict(item.split("=", 1) for item in line.split())
    return line, fields["NodeName"], int(fields["CPUs"]), int(fields["RealMemory"])


def _log_tail(root: Path, n_chars: int = 1500) -> str:
    parts = []
    for path in sorted((root / "log").glob("*")):
        text = path.read_text(errors="replace")[-n_chars:]
        parts.append(f"--- {path.name}\n{text}")
    return "\n".join(parts)


def _wait_for(check, timeout: float, what: str, root: Path) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if check():
            return
        time.sleep(0.25)
    raise SlurmUnavailable(f"{what} not ready after {timeout:.0f} s\n{_log_tail(root)}")


def start(
    root: Path | str, partition: str = "debug", install: bool = True, timeout: float = 60
) -> SlurmCluster:
    """Start a fresh private cluster under ``root`` and wait until its node is idle.

    Stops leftovers of earlier runs first. Raises SlurmUnavailable when the machine cannot run
    SLURM (not root, packages missing and not installable, a system SLURM config that would
    shadow ours, daemons that do not come up); on a failed start everything started is stopped.
    """
    root = Path(root).resolve()
    if os.geteuid() != 0:
        raise SlurmUnavailable("the SLURM harness needs root (slurmd runs the jobs)")
    if install:
        ensure_installed()
    elif missing_binaries():
        raise SlurmUnavailable(f"SLURM binaries missing: {', '.join(missing_binaries())}")
    if SYSTEM_CONF.exists():
        raise SlurmUnavailable(f"{SYSTEM_CONF} exists: a system SLURM would shadow the test one")
    if RUN_CONF_LINK.exists() and not RUN_CONF_LINK.is_symlink():
        raise SlurmUnavailable(f"{RUN_CONF_LINK} is a configless slurmd's: refusing to touch it")
    stop_leftovers()
    stop(root)
    for sub in ("state", "spool", "log", "run", "conf", "munge"):
        shutil.rmtree(root / sub, ignore_errors=True)
        (root / sub).mkdir(parents=True)
    os.chmod(root, 0o755)
    munge_dir = root / "munge"
    os.chmod(munge_dir, 0o755)
    key = munge_dir / "munge.key"
    key.write_bytes(os.urandom(1024))
    os.chmod(key, 0o600)
    socket_path = munge_dir / "munge.socket"
    if len(str(socket_path)) > 100:
        raise SlurmUnavailable(f"root path too long for a unix socket: {root}")

    node_line, node, cpus, memory_mb = _node_line()
    conf = root / "conf" / "slurm.conf"
    conf.write_text(
        string.Template(CONF_TEMPLATE.read_text()).substitute(
            root=root,
            node_name=node,
            node_line=node_line,
            partition=partition,
            other_partition=f"{partition}_other",
            ctld_port=_free_port(),
            slurmd_port=_free_port(),
            munge_socket=socket_path,
        )
    )
    env = dict(os.environ, SLURM_CONF=str(conf))
    daemon_env = dict(env, **{MARKER: str(root)})
    commands = {
        "munged": [
            which("munged"),
            "-F",
            "--force",
            f"--socket={socket_path}",
            f"--key-file={key}",
            f"--pid-file={root / 'run' / 'munged.pid'}",
            f"--seed-file={munge_dir / 'seed'}",
            f"--log-file={root / 'log' / 'munged.log'}",
        ],
        "slurmctld": [which("slurmctld"), "-D", "-f", str(conf)],
        "slurmd": [which("slurmd"), "-D", "-f", str(conf)],
    }
    state = {"root": str(root), "conf": str(conf), "pids": {}}
    t0 = time.monotonic()
    try:
        for name, cmd in commands.items():
            with open(root / "log" / f"{name}.out", "wb") as out:
                proc = subprocess.Popen(
                    cmd,
                    env=daemon_env,
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                    cwd=root,
                )
            state["pids"][name] = [proc.pid, _proc_start_time(proc.pid)]
            (root / STATE_FILE).write_text(json.dumps(state, indent=1))
            if name == "munged":
                _wait_for(lambda: _munge_works(socket_path), 20, "munged", root)
            elif name == "slurmctld":
                _wait_for(lambda: _ok([which("scontrol"), "ping"], env), timeout, "slurmctld", root)
        _wait_for(lambda: _node_state(env) == {"idle"}, timeout, "slurmd (node idle)", root)
        RUN_CONF_LINK.parent.mkdir(parents=True, exist_ok=True)
        if RUN_CONF_LINK.is_symlink():
            RUN_CONF_LINK.unlink()
        RUN_CONF_LINK.symlink_to(root / "conf")
    except BaseException:
        stop(root, grace_s=3)
        raise
    return SlurmCluster(
        root=root,
        conf=conf,
        node=node,
        partition=partition,
        other_partition=f"{partition}_other",
        cpus=cpus,
        memory_mb=memory_mb,
        startup_s=time.monotonic() - t0,
        env=env,
    )


def _ok(cmd: list[str], env: dict[str, str]) -> bool:
    try:
        done = subprocess.run(cmd, env=env, capture_output=True, timeout=10, check=False)
    except subprocess.TimeoutExpired:
        return False
    return done.returncode == 0 and b"DOWN" not in done.stdout


def _munge_works(socket_path: Path) -> bool:
    if not socket_path.exists():
        return False
    try:
        cred = subprocess.run(
            [which("munge"), "-n", "-S", str(socket_path)],
            capture_output=True,
            timeout=5,
            check=True,
        ).stdout
        subprocess.run(
            [which("unmunge"), "-S", str(socket_path)],
            input=cred,
            capture_output=True,
            timeout=5,
            check=True,
        )
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return False
    return True


def _node_state(env: dict[str, str]) -> set[str]:
    """States of the node, one per partition it belongs to (e.g. {"idle"})."""
    try:
        out = subprocess.run(
            [which("sinfo"), "-h", "-N", "-o", "%T"],
            env=env,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        ).stdout
    except subprocess.TimeoutExpired:
        return set()
    return set(out.split())


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] not in ("start", "stop"):
        print("usage: harness.py start|stop ROOT", file=sys.stderr)
        return 2
    action, root = args
    if action == "stop":
        stop(root)
        return 0
    try:
        cluster = start(root)
    except SlurmUnavailable as err:
        print(f"SLURM unavailable: {err}", file=sys.stderr)
        return 3
    print(f"export SLURM_CONF={cluster.conf}")
    print(
        f"# node {cluster.node} ({cluster.cpus} CPUs, {cluster.memory_mb} MB) idle in "
        f"partition {cluster.partition} after {cluster.startup_s:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
