"""Helpers for the Python API tests: the build's programs (ctest sets RELOC_BUILD_DIR) as child
processes, and a DDS domain per run."""
import os
import pathlib
import subprocess
import time

BUILD = pathlib.Path(os.environ.get("RELOC_BUILD_DIR", "build"))


def run_tool(rel, *args, log, timeout=300):
    """Runs BUILD/rel with args; its output goes to `log`; fails the test on a non-zero exit."""
    with open(log, "w") as f:
        rc = subprocess.run([str(BUILD / rel), *map(str, args)], stdout=f, stderr=subprocess.STDOUT,
                            timeout=timeout).returncode
    assert rc == 0, f"{rel} exited {rc}:\n{pathlib.Path(log).read_text()[-3000:]}"


_domain_locks = []


def dds_domain():
    """A DDS domain no other test process holds (the gtest suites use 100..199): the first of
    200..231 whose lock file this process can flock, held until it exits."""
    import fcntl
    import tempfile
    for k in range(32):
        d = 200 + (os.getpid() + k) % 32
        f = open(os.path.join(tempfile.gettempdir(), f"reloc-test-domain-{d}.lock"), "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _domain_locks.append(f)
        return d
    return 200 + os.getpid() % 32


class Server:
    """reloc_server as a child process, stopped (SIGTERM, then SIGKILL) by stop()."""

    def __init__(self, args, log):
        self.log = pathlib.Path(log)
        self._out = open(self.log, "w")
        self.proc = subprocess.Popen([str(BUILD / "server/reloc_server"), *map(str, args)],
                                     stdout=self._out, stderr=subprocess.STDOUT)

    def wait_ready(self, timeout_s=60):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if "ready" in self.log.read_text():
                return
            assert self.proc.poll() is None, f"reloc_server exited:\n{self.log.read_text()[-3000:]}"
            time.sleep(0.2)
        raise AssertionError(f"reloc_server not ready after {timeout_s} s:\n{self.log.read_text()[-3000:]}")

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._out.close()
