"""Where a live view goes (``--view`` of ``rig run``, ``--connect``/``-o`` of ``rig replay``), checked
before anything starts; and a Rerun viewer that listens on 127.0.0.1 unless told otherwise.

rerun-sdk's ``spawn()`` starts a viewer whose gRPC server listens on 0.0.0.0 (every interface) and has no
option to change that (rerun-io/rerun#5882), so the viewer is started here with ``--bind``. A host other
than a loopback address (``--view spawn=0.0.0.0:9876``) lets anyone on the network connect to that viewer,
so it is refused unless the command was told so (``rig run --view-bind-any``).

Nothing goes beyond the machine: a viewer sends usage analytics to Rerun's servers (a DNS query for their
host from its second start on) and writes ``~/.config/rerun/analytics.json`` and
``~/.local/share/rerun/analytics/``. Rerun's documented opt-out, ``rerun analytics disable``, changes the
user's own configuration; per process, its analytics pipeline is off when the environment has ``CI`` set
(``re_analytics``: "Analytics disabled on CI"; rerun 0.47 then writes neither file nor queries anything), so
a viewer spawned here gets ``CI=1`` and never ``FORCE_RERUN_ANALYTICS``, and the user's configuration is
left as it is. (The SDK in this process sends nothing: it only writes the .rrd or talks to the viewer.)
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from sas_rig.control.errors import ConfigError
from sas_rig.rig.errors import ViewerError

DEFAULT_BIND = "127.0.0.1"
DEFAULT_PORT = 9876
MODES = "spawn[=HOST:PORT], connect[=URL] or save=FILE.rrd"


@dataclass(frozen=True)
class ViewTarget:
    """A parsed ``--view`` value."""

    kind: str  # "spawn", "connect" or "save"
    host: str = DEFAULT_BIND
    port: int = DEFAULT_PORT
    url: str | None = None
    path: Path | None = None

    @property
    def mode(self) -> str:
        """The text the viewer feed process takes."""
        if self.kind == "spawn":
            return f"spawn={self.host}:{self.port}"
        if self.kind == "connect":
            return f"connect={self.url}"
        return f"save={self.path}"


def _host_port(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, str(DEFAULT_PORT)
    host = host.strip("[]") or DEFAULT_BIND
    try:
        p = int(port)
    except ValueError:
        p = -1
    if not 1 <= p <= 65535:
        raise ConfigError(f"{what}: port {port!r}: expected 1 to 65535")
    return host, p


def parse_view(text: str, what: str = "--view") -> ViewTarget:
    """Parse ``spawn``, ``spawn=HOST:PORT``, ``connect``, ``connect=URL`` or ``save=FILE.rrd``.

    >>> parse_view("spawn").mode
    'spawn=127.0.0.1:9876'
    >>> parse_view("connect=rerun+http://10.0.0.2:9000/proxy").port
    9000
    """
    kind, sep, arg = text.partition("=")
    if kind == "spawn":
        host, port = _host_port(arg, f"{what} {text!r}") if sep else (DEFAULT_BIND, DEFAULT_PORT)
        return ViewTarget("spawn", host, port)
    if kind == "connect":
        url = arg if sep and arg else f"rerun+http://{DEFAULT_BIND}:{DEFAULT_PORT}/proxy"
        parts = urlsplit(url)
        if parts.scheme not in ("rerun+http", "rerun+https", "rerun") or not parts.hostname:
            raise ConfigError(f"{what} {text!r}: expected a URL like rerun+http://127.0.0.1:9876/proxy")
        try:
            port = parts.port or DEFAULT_PORT
        except ValueError:
            raise ConfigError(f"{what} {text!r}: bad port in the URL") from None
        return ViewTarget("connect", parts.hostname, port, url=url)
    if kind == "save" and sep:
        if not arg:
            raise ConfigError(f"{what} {text!r}: give a file, save=FILE.rrd")
        path = Path(arg)
        if path.suffix != ".rrd":
            raise ConfigError(f"{what} {arg!r}: a Rerun recording's name ends in .rrd")
        return ViewTarget("save", path=path)
    raise ConfigError(f"{what} {text!r}: expected {MODES}")


def listening(host: str, port: int, timeout_s: float = 0.5) -> bool:
    """True when something accepts TCP connections at ``host:port``."""
    try:
        with socket.create_connection((host if host not in ("0.0.0.0", "::") else DEFAULT_BIND, port),
                                      timeout=timeout_s):
            return True
    except OSError:
        return False


def is_loopback(host: str) -> bool:
    """True for an address only this machine reaches (127.0.0.0/8, ::1, localhost).

    >>> [is_loopback(h) for h in ("127.0.0.1", "127.1.2.3", "::1", "localhost", "0.0.0.0", "10.0.0.2", "rig-pc")]
    [True, True, True, True, False, False, False]
    """
    import ipaddress

    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to any interface
        return False


def check_view(target: ViewTarget, *, force: bool = False, inputs=(), bind_any: bool = False) -> None:
    """Everything that can be known before a run: the .rrd may be written, the viewer is there, a viewer
    can be shown at all, a spawned viewer listens on a loopback address unless ``bind_any``. Raises
    ConfigError, OutputExistsError, StorageError or ViewerError with one line."""
    if target.kind == "spawn" and not bind_any and not is_loopback(target.host):
        raise ConfigError(f"--view {target.mode}: a viewer listening on {target.host} takes connections from "
                          f"other machines (anyone who reaches it can send it data and read what it shows); give "
                          f"--view-bind-any to mean that, or leave out the host for {DEFAULT_BIND}")
    if target.kind == "save":
        from sas_rig.rig.outputs import check_new_file

        check_new_file(target.path, force=force, inputs=inputs, what="view file")
    elif target.kind == "connect":
        if not listening(target.host, target.port):
            raise ViewerError(f"no Rerun viewer at {target.url} (start one with: rerun, or use --view spawn "
                              f"or save=FILE.rrd)")
    elif target.kind == "spawn" and not listening(target.host, target.port):
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ViewerError("a viewer window needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                              "save to a .rrd file or connect to a viewer elsewhere instead")
        if viewer_executable() is None:
            raise ViewerError("the rerun viewer executable is not installed (pip install rerun-sdk)")


def viewer_executable() -> str | None:
    """The ``rerun`` executable: beside this Python first (a virtual environment), then on PATH."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("rerun")


def viewer_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a spawned viewer: ``base`` (this process's) with Rerun's analytics off for that
    process only (``CI=1``, no ``FORCE_RERUN_ANALYTICS``; see the module's docstring) and the viewer told
    it is an app of ours (``RERUN_APP_ONLY``: no first-run prompts).

    >>> env = viewer_environment({"FORCE_RERUN_ANALYTICS": "1", "PATH": "/bin"})
    >>> env["CI"], "FORCE_RERUN_ANALYTICS" in env, env["PATH"]
    ('1', False, '/bin')
    """
    env = dict(os.environ if base is None else base, RERUN_APP_ONLY="true", CI="1")
    env.pop("FORCE_RERUN_ANALYTICS", None)
    return env


#: The viewers this process started, which outlive the call that started them: kept, so that the object is
#: not collected while the viewer runs (Python warns of that), and reaped once it ends (:func:`_reap_viewers`).
_RUNNING_VIEWERS: list[subprocess.Popen] = []
_REAP_AT_EXIT = False


def _reap_viewers() -> None:
    """Forget the viewers that have ended (polled: reaped); those still running stay theirs to end."""
    _RUNNING_VIEWERS[:] = [p for p in _RUNNING_VIEWERS if p.poll() is None]


def _keep(proc: subprocess.Popen) -> None:
    global _REAP_AT_EXIT
    if not _REAP_AT_EXIT:
        import atexit

        atexit.register(_reap_viewers)  # at exit too: one that ended since is reaped before the objects go
        _REAP_AT_EXIT = True
    _reap_viewers()
    _RUNNING_VIEWERS.append(proc)


def spawn_viewer(host: str = DEFAULT_BIND, port: int = DEFAULT_PORT, *, memory_limit: str = "25%",
                 executable: str | None = None, timeout_s: float = 15.0) -> int | None:
    """Start a Rerun viewer listening on ``host:port`` (127.0.0.1 by default), detached from this process
    and its terminal; returns its pid, or None when a viewer already listens there. Waits until it accepts
    connections; raises :class:`ViewerError` when it exits first or does not come up in time."""
    if listening(host, port):
        return None
    exe = executable or viewer_executable()
    if exe is None:
        raise ViewerError("the rerun viewer executable is not installed (pip install rerun-sdk)")
    import tempfile

    cmd = [exe, "--bind", host, "--port", str(port), "--memory-limit", memory_limit]
    env = viewer_environment()
    with tempfile.TemporaryFile() as errors:  # a file, not a pipe: the viewer outlives this function
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=errors,
                                start_new_session=True, env=env)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if listening(host, port, 0.2):
                _keep(proc)
                return proc.pid
            if proc.poll() is not None:
                errors.seek(0)
                text = errors.read().decode(errors="replace")
                lines = [x.strip() for x in text.splitlines() if "rror" in x]
                raise ViewerError(f"the Rerun viewer exited at start ({lines[-1] if lines else proc.returncode})")
            time.sleep(0.05)
    proc.kill()
    proc.wait()
    raise ViewerError(f"the Rerun viewer did not listen on {host}:{port} within {timeout_s:g} s")
