"""Two "hosts" for tests: two Linux network namespaces joined by one veth pair, with addresses
that exist only inside them (10.231.0.1 and 10.231.0.2), made by the test and removed after
it (the processes started in them stopped first). Needs root and ``ip``; ``TwoHosts.make``
says why not otherwise, and the tests skip with that reason."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from dataclasses import dataclass, field

SUBNET = "10.231.0"


class NamespaceUnavailable(RuntimeError):
    """Network namespaces cannot be made here (not root, no ``ip``, no permission)."""


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        raise NamespaceUnavailable(f"ip {' '.join(args)}: {done.stderr.strip()}")


@dataclass
class TwoHosts:
    """Namespaces ``names`` (host a, host b) at ``addresses``; processes started with
    ``start`` are stopped by ``close``."""

    names: tuple[str, str]
    addresses: tuple[str, str] = (f"{SUBNET}.1", f"{SUBNET}.2")
    processes: list[subprocess.Popen] = field(default_factory=list)

    @classmethod
    def make(cls) -> TwoHosts:
        if os.geteuid() != 0:
            raise NamespaceUnavailable("network namespaces need root")
        if shutil.which("ip") is None:
            raise NamespaceUnavailable("no `ip` command (iproute2)")
        tag = f"{os.getpid() % 100000}"
        hosts = cls((f"los{tag}a", f"los{tag}b"))
        veth = (f"lv{tag}a", f"lv{tag}b")
        try:
            for name in hosts.names:
                _ip("netns", "add", name)
            _ip("link", "add", veth[0], "type", "veth", "peer", "name", veth[1])
            for name, dev, address in zip(hosts.names, veth, hosts.addresses, strict=True):
                _ip("link", "set", dev, "netns", name)
                _ip("-n", name, "addr", "add", f"{address}/24", "dev", dev)
                _ip("-n", name, "link", "set", dev, "up")
                _ip("-n", name, "link", "set", "lo", "up")
        except NamespaceUnavailable:
            hosts.close()
            raise
        return hosts

    def command(self, host: int, *argv: str) -> list[str]:
        """argv run in host 0 or 1 (``ip netns exec``; the environment passes through)."""
        return ["ip", "netns", "exec", self.names[host], *argv]

    def start(self, host: int, *argv: str, **kwargs) -> subprocess.Popen:
        process = subprocess.Popen(self.command(host, *argv), start_new_session=True, **kwargs)
        self.processes.append(process)
        return process

    def close(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=30)
        for name in self.names:
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=30)
