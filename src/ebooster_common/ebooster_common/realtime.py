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
"""

from __future__ import annotations

import os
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


@dataclass(frozen=True)
class ThreadSched:
    """One thread's scheduling, as /proc shows it."""

    tid: int
    name: str
    policy: int  # os.SCHED_OTHER, os.SCHED_FIFO, ...
    priority: int  # the real-time priority (0 for normal threads)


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
        # fields[0] is the stat file's field 3 (state): rt_priority is field 40, policy 41
        out.append(ThreadSched(tid, name, int(fields[38]), int(fields[37])))
    return out
