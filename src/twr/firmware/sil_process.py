"""The compiled firmware of ``twr sil`` as a child process, so that the user's C cannot take
twr down with it: a segfault, an ``abort()``, an ``exit()`` or an endless loop in the
firmware ends the child, and twr reports it in one line (:class:`FirmwareFault`) naming the
folder, the firmware function that was running and what happened.

The child is the export folder's C linked with ``board_sil.c`` and :data:`HOST_MAIN`, a small
loop that reads requests on a copy of its stdin and answers on a copy of its stdout (the
firmware's own stdin and stdout are /dev/null, its stderr a file whose last line a fault
quotes). Numbers
cross as native doubles and 32-bit integers (the child is built on this host), so a healthy
firmware gives the bits the in-process library gave.

======  ================================================  ===================================
opcode  request (after the opcode byte)                   answer
======  ================================================  ===================================
``I``   none                                              int32 error of twr_example_init(),
                                                          int32 sizeof(twr_real)
``S``   int32 n, double speed_ref (m/s), n x 4 doubles    n doubles torque (N m), n int32
        state (m, m/s, rad, rad/s)                        fault status (0 none)
``F``   int32 n                                           int32 0 (1: no memory)
``U``   int32 n, n x 4 doubles readings, n doubles        n x 4 doubles estimates
        command (N m or V)
======  ================================================  ===================================

Every answer is awaited for at most a time limit (:class:`TimeLimits`: one for
``twr_example_init()``, one per member and control step, one for the whole run's time inside
the firmware); the child also holds a CPU-time limit of its own, so that it dies even when twr
is killed. It runs in its own process group: Ctrl-C interrupts twr, which stops the child.
"""

from __future__ import annotations

import math
import os
import select
import signal
import struct
import subprocess
import tempfile
import time
import weakref
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["FirmwareFault", "FirmwareProcess", "TimeLimits", "HOST_MAIN", "MAX_MEMBERS"]

#: The most members one request may carry (the child allocates their rows).
MAX_MEMBERS = 1_000_000

#: The host side of the child: the request loop of the module docstring.
HOST_MAIN = r"""/* sil_host.c: the export folder's firmware as a child process of twr sil. */
#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <unistd.h>

int twr_sil_init(void);
int twr_sil_step(const double state[4], double speed_ref, double *torque);
int twr_sil_real_size(void);
#if defined(TWR_SIL_COMPLEMENTARY) || defined(TWR_SIL_KALMAN)
#define TWR_SIL_FILTER 1
int twr_sil_cf_size(void);
void twr_sil_cf_init(void *f);
void twr_sil_cf_update(void *f, const double r[4], double input, double out[4]);
#endif

#define MAX_MEMBERS @MAX_MEMBERS@

static int request_fd = 0, answer_fd = 1;

static int get(void *buf, size_t n) {
    char *p = (char *)buf;
    while (n > 0) {
        ssize_t k = read(request_fd, p, n);
        if (k <= 0) return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

static int put(const void *buf, size_t n) {
    const char *p = (const char *)buf;
    while (n > 0) {
        ssize_t k = write(answer_fd, p, n);
        if (k <= 0) return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

static int get_count(int32_t *n) { return get(n, sizeof *n) || *n < 0 || *n > MAX_MEMBERS; }

int main(int argc, char **argv) {
    unsigned char op;
    int null;
#ifdef TWR_SIL_FILTER
    unsigned char *filters = NULL;
    size_t filter_size = 0;
    int32_t filter_n = 0;
#endif
    if (argc > 1) { /* CPU seconds: the child ends even if twr is killed */
        struct rlimit cpu;
        cpu.rlim_cur = cpu.rlim_max = (rlim_t)atol(argv[1]);
        setrlimit(RLIMIT_CPU, &cpu);
    }
    /* the firmware's own stdin and stdout are /dev/null: a getchar() or printf() in it
     * cannot take or add bytes of the requests and answers */
    request_fd = dup(0);
    answer_fd = dup(1);
    null = open("/dev/null", O_RDWR);
    if (request_fd < 0 || answer_fd < 0 || null < 0) return 252;
    if (dup2(null, 0) < 0 || dup2(null, 1) < 0) return 252;
    close(null);
    while (get(&op, 1) == 0) {
        if (op == 'I') {
            int32_t out[2];
            out[0] = twr_sil_init();
            out[1] = twr_sil_real_size();
            if (put(out, sizeof out)) return 250;
        } else if (op == 'S') {
            int32_t n, i, *fault;
            double ref, *rows, *torque;
            if (get_count(&n) || get(&ref, sizeof ref)) return 250;
            rows = (double *)malloc(sizeof(double) * 4 * ((size_t)n + 1));
            torque = (double *)malloc(sizeof(double) * ((size_t)n + 1));
            fault = (int32_t *)malloc(sizeof(int32_t) * ((size_t)n + 1));
            if (!rows || !torque || !fault) return 251;
            if (get(rows, sizeof(double) * 4 * (size_t)n)) return 250;
            for (i = 0; i < n; ++i) fault[i] = twr_sil_step(rows + 4 * i, ref, torque + i);
            if (put(torque, sizeof(double) * (size_t)n) || put(fault, sizeof(int32_t) * (size_t)n))
                return 250;
            free(rows);
            free(torque);
            free(fault);
#ifdef TWR_SIL_FILTER
        } else if (op == 'F') {
            int32_t n, i, status = 0;
            if (get_count(&n)) return 250;
            free(filters);
            filter_size = (size_t)twr_sil_cf_size();
            filters = (unsigned char *)calloc((size_t)n + 1, filter_size);
            filter_n = filters ? n : 0;
            if (!filters) status = 1;
            for (i = 0; i < filter_n; ++i) twr_sil_cf_init(filters + (size_t)i * filter_size);
            if (put(&status, sizeof status)) return 250;
        } else if (op == 'U') {
            int32_t n, i;
            double *readings, *command, *out;
            if (get_count(&n) || n > filter_n) return 250;
            readings = (double *)malloc(sizeof(double) * 4 * ((size_t)n + 1));
            command = (double *)malloc(sizeof(double) * ((size_t)n + 1));
            out = (double *)malloc(sizeof(double) * 4 * ((size_t)n + 1));
            if (!readings || !command || !out) return 251;
            if (get(readings, sizeof(double) * 4 * (size_t)n) ||
                get(command, sizeof(double) * (size_t)n))
                return 250;
            for (i = 0; i < n; ++i)
                twr_sil_cf_update(filters + (size_t)i * filter_size, readings + 4 * i, command[i],
                                  out + 4 * i);
            if (put(out, sizeof(double) * 4 * (size_t)n)) return 250;
            free(readings);
            free(command);
            free(out);
#endif
        } else {
            return 250;
        }
    }
    return 0;
}
""".replace("@MAX_MEMBERS@", str(MAX_MEMBERS))

#: Exit statuses of HOST_MAIN itself (not the firmware's).
_HOST_STATUS = {250: "a broken request", 251: "no memory for the request", 252: "no /dev/null"}


class FirmwareFault(RuntimeError):
    """The firmware crashed, ended the program, hung or gave a non-finite command.
    ``kind`` is one of :data:`FirmwareFault.KINDS`."""

    KINDS = ("crashed", "exited", "hung", "nonfinite", "unknown_fault")

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class TimeLimits:
    """How long twr waits for the firmware, s (wall clock): ``init`` for
    ``twr_example_init()``, ``step`` per member for one control step (or one filter
    update), ``run`` for all the calls of a run together. Each in (0, 86400] s."""

    init: float = 10.0
    step: float = 1.0
    run: float = 600.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and 0 < value <= 86400):
                raise ValueError(
                    f"TimeLimits.{f.name} must be a number in (0, 86400] s; got {value!r}"
                )


def _stop(process: subprocess.Popen, stderr) -> None:
    """Kill the child's process group (the firmware may have forked) and reap it."""
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        process.wait()
    for stream in (process.stdin, process.stdout, stderr):
        try:
            stream.close()
        except OSError:
            pass


class FirmwareProcess:
    """The child running ``executable`` (a build of :data:`HOST_MAIN` with the firmware of
    ``folder``), and the requests of the module docstring with their time limits."""

    def __init__(self, executable, folder, limits: TimeLimits | None = None) -> None:
        self.folder = str(folder)
        self.limits = limits or TimeLimits()
        self.spent = 0.0  # s inside the firmware so far
        self._fault: FirmwareFault | None = None
        self._stderr = tempfile.TemporaryFile()
        cpu_seconds = math.ceil(self.limits.init + self.limits.run) + 10
        self._process = subprocess.Popen(
            [str(executable), str(cpu_seconds)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            process_group=0,  # Ctrl-C reaches twr, which stops the child
        )
        self._finalizer = weakref.finalize(self, _stop, self._process, self._stderr)

    def close(self) -> None:
        """Stop the child (idempotent)."""
        self._finalizer()

    # -- the requests ------------------------------------------------------------------
    def init(self) -> tuple[int, int]:
        """(the error of ``twr_example_init()``, 0 for none; ``sizeof(twr_real)``)."""
        reply = self._request(b"I", 8, "twr_example_init()", self.limits.init)
        return struct.unpack("=ii", reply)

    def step(self, states: np.ndarray, speed_ref: float) -> tuple[np.ndarray, np.ndarray]:
        """One ``twr_example_step()`` per row of ``states`` (n, 4): (torques, N m; faults)."""
        states = np.ascontiguousarray(states, dtype=np.float64).reshape(-1, 4)
        n = self._count(len(states))
        payload = struct.pack("=id", n, float(speed_ref)) + states.tobytes()
        reply = self._request(b"S" + payload, 12 * n, "twr_example_step()", self._per(n))
        torque = np.frombuffer(reply[: 8 * n], dtype=np.float64).copy()
        fault = np.frombuffer(reply[8 * n :], dtype=np.int32).copy()
        return torque, fault

    def start_filters(self, n: int) -> None:
        """Reset ``n`` members' C filters of the folder."""
        reply = self._request(b"F" + struct.pack("=i", self._count(n)), 4, "the filter's reset",
                              self._per(n))  # fmt: skip
        if struct.unpack("=i", reply)[0] != 0:
            raise MemoryError(f"{self.folder}: no memory for {n} members' filters")

    def update_filters(self, readings: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The (n, 4) estimates of the members' C filters from ``readings`` (n, 4) and the
        command of the period that ends (n,)."""
        readings = np.ascontiguousarray(readings, dtype=np.float64).reshape(-1, 4)
        n = self._count(len(readings))
        command = np.ascontiguousarray(np.broadcast_to(command, (n,)), dtype=np.float64)
        payload = struct.pack("=i", n) + readings.tobytes() + command.tobytes()
        reply = self._request(b"U" + payload, 32 * n, "the filter's update", self._per(n))
        return np.frombuffer(reply, dtype=np.float64).reshape(n, 4).copy()

    # -- the mechanics -----------------------------------------------------------------
    def _per(self, n: int) -> float:
        return self.limits.step * max(n, 1)

    def _count(self, n: int) -> int:
        if not 0 <= n <= MAX_MEMBERS:
            raise ValueError(f"twr sil runs at most {MAX_MEMBERS} members; got {n}")
        return n

    def _request(self, request: bytes, size: int, what: str, limit: float) -> bytes:
        """Send ``request``, return the ``size`` bytes of the answer, waiting at most
        ``limit`` s (and no longer than what is left of the run's limit)."""
        if self._fault is not None:
            raise self._fault
        left = self.limits.run - self.spent
        wait = min(limit, left)
        start = time.monotonic()
        deadline = start + wait
        try:
            self._send(request, deadline, what)
            return self._receive(size, deadline, what)
        except _TimedOut:
            if wait < limit:
                text = f"the run's time limit of {self.limits.run:g} s inside the firmware ran out"
            else:
                text = f"{what} did not return within {limit:g} s (an endless loop?)"
            self._fail(f"{text}; twr stopped it", "hung")
        finally:
            self.spent += time.monotonic() - start

    def _send(self, data: bytes, deadline: float, what: str) -> None:
        fd = self._process.stdin.fileno()
        view = memoryview(data)
        while view:
            self._wait(fd, deadline, write=True)
            try:
                view = view[os.write(fd, view) :]
            except BrokenPipeError:
                self._died(what)

    def _receive(self, size: int, deadline: float, what: str) -> bytes:
        fd = self._process.stdout.fileno()
        parts, got = [], 0
        while got < size:
            self._wait(fd, deadline)
            chunk = os.read(fd, size - got)
            if not chunk:
                self._died(what)
            parts.append(chunk)
            got += len(chunk)
        return b"".join(parts)

    @staticmethod
    def _wait(fd: int, deadline: float, write: bool = False) -> None:
        left = deadline - time.monotonic()
        if left <= 0:
            raise _TimedOut
        ready = select.select([], [fd], [], left) if write else select.select([fd], [], [], left)
        if not any(ready):
            raise _TimedOut

    def _died(self, what: str) -> None:
        """The child closed its end: say how it ended."""
        try:
            code = self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._fail(f"the firmware closed its pipe in {what}", "crashed")
        if code < 0:
            name = signal.Signals(-code).name
            meaning = signal.strsignal(-code) or name
            self._fail(f"the firmware crashed in {what}: {name} ({meaning})", "crashed")
        if code in _HOST_STATUS:
            self._fail(f"the firmware's host loop stopped on {_HOST_STATUS[code]} in {what}",
                       "crashed")  # fmt: skip
        self._fail(
            f"the firmware ended the program (exit status {code}) in {what}; firmware must "
            "return from it",
            "exited",
        )

    def _fail(self, text: str, kind: str):
        last = self._last_stderr_line()
        said = f" (it printed: {last})" if last else ""
        self._fault = FirmwareFault(f"{self.folder}: {text}{said}", kind)
        self.close()
        raise self._fault

    def _last_stderr_line(self) -> str:
        try:
            self._stderr.seek(max(0, os.fstat(self._stderr.fileno()).st_size - 400))
            lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        except (OSError, ValueError):
            return ""
        return lines[-1].strip()[:200] if lines else ""


class _TimedOut(Exception):
    """A deadline of :meth:`FirmwareProcess._request` passed."""
