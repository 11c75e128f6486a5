"""Real-time scheduling of a node's loop thread, and no other (ROS-free; Linux).

A node that runs a control loop (the plant and the pressure controller at 1 kHz, the inverse
model, the ACC planner and the emergency brake at 100 / 50 Hz) raises its own loop thread to
SCHED_FIFO once everything is built, with the reset-on-fork flag, the middleware's user-data
receptions one below it and its other threads two below (:func:`promote_receivers`):

- The middleware's threads (Fast DDS: ``dds.ev.*`` events and discovery, ``dds.udp.*`` and
  ``dds.shm.*`` receptions, ``dds.asyn.*``) are below the loop, not at its priority: FIFO
  threads of equal priority are not time-sliced, so the discovery work a new participant
  brings (every visiting tool: ``ros2 topic echo``, the CLI's daemon) would run ahead of the
  loop, and a loop thread cannot preempt them.
- Threads the loop thread creates later (a worker that writes the learned PV model, threads
  the middleware starts for a new endpoint) start at normal priority (SCHED_RESET_ON_FORK).

The loop still preempts every normal thread, the middleware's included, whenever it is ready
to run; what the middleware does for a visitor waits until the loop sleeps.

Real-time threads have a budget per CPU. Linux stops every SCHED_FIFO/RR thread of a CPU for
the rest of a ``sched_rt_period_us`` window (1 s) once they have run ``sched_rt_runtime_us``
(950 ms) in it ("sched: RT throttling activated" in the kernel log), so that normal tasks get
at least 5 %. A loop that shares a CPU with enough other real-time work is then held for up to
50 ms at once: that was the 50-ms stall a visitor's start-up caused (a ``perf sched`` trace
showed the plant's loop runnable and a normal process running meanwhile). The 1 kHz pair and
their receptions take ~100 % of one CPU together on this project's 2-CPU reference machine,
and the kernel kept both loops on one CPU while they hand each other their samples. Hence
:func:`pin_this_thread`: each loop thread gets a CPU of its own
(``EBOOSTER_LOOP_CPU``, set by scripts/start_graph.sh: the plant's the last CPU the graph may
use, the controller's the one before), and the 100 / 50 Hz chain runs at normal priority with
a raised weight (``nice -10``) instead of SCHED_FIFO. No CPU then carries more than ~60 % of
real-time work, under visitors too (``benchmarks/bench_visitors.py`` reports each node's
share), where a loop takes ~40 % of its CPU. On a host where Python runs 1.5 x slower the loops
take 63-68 % and a CPU 75-80 % with the receptions: the budget is then exceeded whenever a
process starts beside the graph, and the holds come back (``benchmarks/graph_run.py``,
``SLOW_LOOP_SHARE``). Making the middleware's other threads normal (nice -15) or the
receptions normal (nice -20) instead was measured there and is worse: the holds stay, and the
controller's answers come late (137 drive trips in 120 s with visitors).
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass

#: The environment variable that asks a node for a real-time loop thread (1-99; 0 or unset:
#: normal scheduling). scripts/start_graph.sh sets it per node.
ENV = "EBOOSTER_RT_PRIORITY"


def requested_priority(environ: dict[str, str] | None = None) -> int:
    """The SCHED_FIFO priority asked for in ``EBOOSTER_RT_PRIORITY`` (0: none). Raises
    ValueError with the reason for anything but an integer in 0-99."""
    text = (os.environ if environ is None else environ).get(ENV, "").strip()
    if not text:
        return 0
    try:
        prio = int(text)
    except ValueError:
        raise ValueError(f"{ENV}={text!r}: not an integer (1-99, 0 for none)") from None
    if not 0 <= prio <= 99:
        raise ValueError(f"{ENV}={prio}: outside 0-99")
    return prio


def promote_this_thread(priority: int) -> str:
    """Run the calling thread (only it) under SCHED_FIFO ``priority``, with reset-on-fork.
    Returns '' on success, else why not (no right to real-time scheduling: root or
    CAP_SYS_NICE and an RLIMIT_RTPRIO; the thread then keeps its normal scheduling)."""
    if priority <= 0:
        return ""
    policy = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
    try:
        # pid 0 is the calling thread: Linux schedules threads, not processes
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except PermissionError:
        return f"no right to SCHED_FIFO {priority} here (root or CAP_SYS_NICE)"
    except OSError as exc:
        return f"SCHED_FIFO {priority}: {exc.strerror}"
    return ""


#: The environment variable that pins a node's loop thread to one CPU (a CPU number; unset or
#: empty: no pinning). scripts/start_graph.sh sets it for the 1 kHz pair.
CPU_ENV = "EBOOSTER_LOOP_CPU"


def requested_cpu(environ: dict[str, str] | None = None) -> int | None:
    """The CPU asked for in ``EBOOSTER_LOOP_CPU`` (None: none). Raises ValueError with the
    reason for anything but a CPU this process may run on."""
    text = (os.environ if environ is None else environ).get(CPU_ENV, "").strip()
    if not text:
        return None
    try:
        cpu = int(text)
    except ValueError:
        raise ValueError(f"{CPU_ENV}={text!r}: not a CPU number") from None
    allowed = sorted(os.sched_getaffinity(0))
    if cpu not in allowed:
        raise ValueError(f"{CPU_ENV}={cpu}: not one of this process's CPUs {allowed}")
    return cpu


def pin_this_thread(cpu: int | None) -> str:
    """Keep the calling thread (only it: Linux sets affinity per thread) on ``cpu``. Returns ''
    on success or when ``cpu`` is None, else why not."""
    if cpu is None:
        return ""
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        return f"CPU {cpu}: {exc.strerror}"
    return ""


def rt_budget() -> tuple[int, int]:
    """The kernel's real-time budget: (``sched_rt_runtime_us``, ``sched_rt_period_us``); a
    runtime of -1 is no limit."""
    base = "/proc/sys/kernel/"
    with open(base + "sched_rt_runtime_us", encoding="ascii") as f:
        runtime = int(f.read())
    with open(base + "sched_rt_period_us", encoding="ascii") as f:
        period = int(f.read())
    return runtime, period


#: RTPS well-known ports (DDSI-RTPS 2.x, 9.6.1.1): PB + DG * domain + d3 + PG * participant is
#: a participant's user-traffic unicast port; discovery (metatraffic) uses d0 and d1.
PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN, USER_UNICAST_OFFSET = 7400, 250, 2, 11
MAX_PARTICIPANTS = 120  # per host and domain (Fast DDS's default search range)


def is_user_data_receiver(thread_name: str, domain: int) -> bool:
    """Whether ``thread_name`` is one of Fast DDS's reception threads of the user-traffic
    unicast port of a participant of ``domain`` (``dds.shm.<port>`` shared memory,
    ``dds.udp.<port>`` UDP): the threads that hand the loop its samples and commands. The
    discovery receptions (metatraffic ports), the event thread and the rest are not."""
    prefix, _, port = thread_name.rpartition(".")
    if prefix not in ("dds.shm", "dds.udp") or not port.isdigit():
        return False
    k = int(port) - PORT_BASE - DOMAIN_GAIN * domain - USER_UNICAST_OFFSET
    return 0 <= k < PARTICIPANT_GAIN * MAX_PARTICIPANTS and k % PARTICIPANT_GAIN == 0


def promote_receivers(priority: int, domain: int, pid: int = 0) -> list[str]:
    """Run the user-data reception threads of process ``pid`` (0: this one) under SCHED_FIFO
    ``priority`` (the loop's less one: they hand it its inputs, so a normal process on the
    same core must not delay them, but the loop preempts them), and the middleware's other
    threads (``dds.*``: discovery, events) one below them: they share locks with the loop's
    path (the graph cache, the writers), and a holder preempted by a normal process would
    hold the loop up (priority inversion), but their work waits for the loop and its inputs.
    Returns the user-data threads raised."""
    raised = []
    for t in thread_scheduling(pid or os.getpid()):
        if is_user_data_receiver(t.name, domain):
            prio = priority
        elif t.name.startswith("dds."):
            prio = max(1, priority - 1)
        else:
            continue
        try:
            os.sched_setscheduler(t.tid, os.SCHED_FIFO, os.sched_param(prio))
        except (PermissionError, ProcessLookupError):
            continue
        if prio == priority:
            raised.append(t.name)
    return raised


CLK_TCK = os.sysconf("SC_CLK_TCK")  # /proc's time unit [1/s]


@dataclass(frozen=True)
class ThreadSched:
    """One thread's scheduling, as /proc shows it."""

    tid: int
    name: str
    policy: int  # os.SCHED_OTHER, os.SCHED_FIFO, ...
    priority: int  # the real-time priority (0 for normal threads)
    cpu_time: float = 0.0  # [s] user + system time the thread has run


def thread_scheduling(pid: int) -> list[ThreadSched]:
    """Every thread of process ``pid`` with its policy and real-time priority (what
    ``ps -L -o tid,cls,rtprio,comm -p PID`` shows). Threads that end meanwhile are left out."""
    out = []
    try:
        tids = sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except FileNotFoundError:
        return []
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat", encoding="utf-8") as f:
                stat = f.read()
        except (FileNotFoundError, ProcessLookupError):
            continue
        # the name is in parentheses and may hold spaces; the fields after it are fixed
        name = stat[stat.index("(") + 1 : stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2 :].split()
        # fields[0] is the stat file's field 3 (state): utime, stime are fields 14, 15,
        # rt_priority is field 40, policy 41
        ticks = int(fields[11]) + int(fields[12])
        out.append(ThreadSched(tid, name, int(fields[38]), int(fields[37]), ticks / CLK_TCK))
    return out


def cpu_steal() -> dict[int, float]:
    """[s] per CPU that the hypervisor did not run this machine's virtual CPU although it had
    work (the steal column of /proc/stat; 0 on bare metal). A loop whose CPU is stolen stalls
    whatever its priority: such stalls are the host's, not the graph's."""
    out = {}
    with open("/proc/stat", encoding="ascii") as f:
        for line in f:
            name, *cols = line.split()
            if name.startswith("cpu") and name != "cpu":
                out[int(name[3:])] = int(cols[7]) / CLK_TCK
    return out


class StealRecorder:
    """Samples :func:`cpu_steal` every ``period`` [s] in a thread of its own and keeps the
    increments with their wall time, so a stall can be told from the host's steal."""

    def __init__(self, period: float = 0.004) -> None:
        self.period = period
        self.events: list[tuple[float, int, float]] = []  # (time.time(), cpu, stolen [s])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="steal", daemon=True)

    def start(self) -> StealRecorder:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def __enter__(self) -> StealRecorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        last = cpu_steal()
        while not self._stop.wait(self.period):
            now, cur = time.time(), cpu_steal()
            for cpu, v in cur.items():
                if v > last.get(cpu, v):
                    self.events.append((now, cpu, v - last[cpu]))
            last = cur

    def stolen(self, t0: float, t1: float) -> float:
        """[s] stolen from any CPU, recorded between wall times ``t0`` and ``t1``."""
        return sum(d for t, _, d in self.events if t0 <= t <= t1)


class GcPauses:
    """The garbage collector's pauses in this process (``gc.callbacks``): the longest one and
    how many took over ``threshold`` [s]. A collection runs in whichever thread allocates when
    a generation fills, the loop thread included, and holds it meanwhile; what the process
    built before its loop is frozen (``gc.freeze`` in node_tools.main), so only what came later
    is scanned. Every node's /diagnostics reports these (``gc_worst_ms``, ``gc_over_1ms``)."""

    def __init__(self, threshold: float = 1e-3) -> None:
        self.threshold = threshold
        self.worst = 0.0  # [s]
        self.over = 0
        self._t0 = 0.0

    def install(self) -> GcPauses:
        import gc

        gc.callbacks.append(self._callback)
        return self

    def _callback(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        d = time.perf_counter() - self._t0
        self.worst = max(self.worst, d)
        self.over += d > self.threshold
