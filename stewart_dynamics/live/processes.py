"""
The nodes as subprocesses, for the live verbs (``demo``, ``golden``) and the tests.

No ROS import: a node runs as ``python -m stewart_dynamics.node.node --ros-args ...`` with this
interpreter, its output in a log file, in its own session (a Ctrl-C of the terminal reaches it
through :meth:`NodeProcess.stop`, not twice). :func:`isolated_environment` gives the environment
that keeps a demo off other ROS graphs.
"""

from __future__ import annotations

import os
from pathlib import Path
import random
import signal
import subprocess
import sys
from typing import Dict, List, Mapping, Optional, Sequence

from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE, normalize_namespace

__all__ = [
    'NodeProcess',
    'isolated_environment',
    'enter_isolated_environment',
    'namespaced_parameter_file',
    'FEEDFORWARD_NODE_MODULE',
    'SIM_NODE_MODULE',
]

#: Domain ids drawn for an isolated run: valid for Fast DDS (0..232) and away from 0.
DOMAIN_RANGE = (100, 232)


def isolated_environment(env: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """
    Return ``env`` (default ``os.environ``) with an isolated ROS domain and localhost discovery.

    ``ROS_DOMAIN_ID``: kept if set, else a random one in :data:`DOMAIN_RANGE`;
    ``ROS_AUTOMATIC_DISCOVERY_RANGE``: kept if set, else ``LOCALHOST``. The player refuses a
    domain where a second node publishes the outputs it records.
    """
    out = dict(os.environ if env is None else env)
    if 'ROS_DOMAIN_ID' not in out:
        out['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(*DOMAIN_RANGE))
    out.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return out


def enter_isolated_environment() -> Dict[str, str]:
    """
    Set the domain and discovery range of :func:`isolated_environment` in ``os.environ``.

    For a live run whose nodes are subprocesses and whose player runs in this process; returns
    the environment for the subprocesses.
    """
    env = isolated_environment()
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        os.environ[key] = env[key]
    return env


def namespaced_parameter_file(params: Path, directory: Path) -> Path:
    """
    Return a copy of ``params`` (in ``directory``) whose node section applies in any namespace.

    rcl matches a plain ``stewart_feedforward:`` key against ``/stewart_feedforward`` only; the
    copy keys it ``/**/stewart_feedforward`` (the loader of the offline tools reads both).
    """
    import yaml

    doc = yaml.safe_load(Path(params).read_text())
    if isinstance(doc, dict) and FEEDFORWARD_NODE in doc:
        doc = {(f'/**/{k}' if k == FEEDFORWARD_NODE else k): v for k, v in doc.items()}
    out = Path(directory) / f'{Path(params).stem}.namespaced.yaml'
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


#: The module of the feedforward node (``stewart_feedforward``) and of the plant node.
FEEDFORWARD_NODE_MODULE = 'stewart_dynamics.node.node'
SIM_NODE_MODULE = 'stewart_dynamics.node.sim_node'


class NodeProcess:
    """
    A node as a subprocess (``python -m MODULE --ros-args ...``), output to ``log_path``.

    ``params``: the feedforward node's parameter file (``None``: none, e.g. for the plant node);
    ``env``: its environment (domain); ``namespace``: where it runs (``''``: the root namespace;
    otherwise the node is remapped with ``__ns`` and its parameter file rewritten next to the log
    by :func:`namespaced_parameter_file`); ``overrides``: ROS parameters ``name:=value`` given
    with ``-p`` after the file (they win over it); ``module``: the node's module (default the
    feedforward node, :data:`FEEDFORWARD_NODE_MODULE`). :meth:`stop` sends SIGINT, then SIGTERM,
    then SIGKILL, each wait bounded.
    """

    def __init__(
        self,
        params: Optional[Path],
        log_path: Path,
        env: Optional[Mapping[str, str]] = None,
        namespace: str = '',
        *,
        overrides: Sequence[str] = (),
        module: str = FEEDFORWARD_NODE_MODULE,
    ):
        self.log_path = Path(log_path)
        self.namespace = normalize_namespace(namespace)
        if self.namespace and params is not None:
            params = namespaced_parameter_file(Path(params), self.log_path.parent)
        self.command: List[str] = [sys.executable, '-m', module, '--ros-args']
        if self.namespace:
            self.command += ['-r', f'__ns:={self.namespace}']
        if params is not None:
            self.command += ['--params-file', str(params)]
        for o in overrides:
            self.command += ['-p', o]
        self._log = open(self.log_path, 'wb')
        try:
            self.proc = subprocess.Popen(
                self.command,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=None if env is None else dict(env),
                start_new_session=True,
            )
        except BaseException:
            self._log.close()
            raise

    @property
    def pid(self) -> int:
        """Return the process id of the node."""
        return self.proc.pid

    def stop(self) -> Optional[int]:
        """Stop the node (SIGINT, SIGTERM, SIGKILL, bounded waits); return its exit status."""
        try:
            for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                if self.proc.poll() is not None:
                    break
                self.proc.send_signal(sig)
                try:
                    self.proc.wait(timeout=wait)
                except subprocess.TimeoutExpired:
                    continue
        finally:
            self._log.close()
        return self.proc.returncode

    def log_tail(self, n: int = 5) -> str:
        """Return the last ``n`` lines of the node's log, joined by ``' | '``."""
        try:
            lines = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return ' | '.join(lines[-n:])
