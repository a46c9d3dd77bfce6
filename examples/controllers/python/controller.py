#!/usr/bin/env python3
"""A deburr controller in Python: one setpoint per tick from the real planner, feedback every tick.

    pip install iceoryx2==0.10.0
    DEBURR_IOX_PREFIX=cell3_ python3 examples/controllers/python/controller.py --period-ms 40
    DEBURR_IOX_PREFIX=cell3_ deburr planner            # either may start first

It follows docs/controller-contract.md the way a cell integrator's own process would, with only
the iceoryx2 Python bindings and the generated ipc/python/deburr_wire.py:

* it subscribes to ``<ns>/setpoints`` with a buffer of exactly the lookahead and publishes
  ``<ns>/feedback`` every tick, from before the first setpoint (``last_consumed_seq`` =
  NO_SEQ_CONSUMED) to the end, echoing the job fingerprint and its process id;
* it starts only at a setpoint flagged ``stream_start``, then takes exactly the next sequence
  number: an older one is a duplicate (dropped, without using up the tick), a newer one a gap
  (fault); a setpoint of another job, a failed reach or a malformed flag is refused (fault);
* a tick with nothing to take after the start is an underrun: it holds the last setpoint;
* it finishes at the setpoint flagged ``end_of_job``.

What it commands is what it took (no interpolation here); a real controller hands each taken
setpoint to its robot and also checks joint limits and speeds, as ``deburr controller`` does.
``--record FILE`` writes one line per taken setpoint: its seq, then the six joint angles exactly
as a .trj row prints them (``%5.9f`` and a space each), so a test can compare with ``deburr plan``.
Exit status 0 once the end of the job was taken, 1 on a fault, a planner-ended job or a timeout.
"""

import argparse
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "ipc", "python"))

import deburr_iox  # noqa: E402
import deburr_wire as wire  # noqa: E402

PREFILL_S = 0.5
"""How long the first setpoint waits in the buffer before the job starts (as deburr's controller)."""


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--service", default=wire.DEFAULT_NAMESPACE, help="service namespace")
    p.add_argument("--lookahead", type=int, default=wire.DEFAULT_LOOKAHEAD, help="setpoint buffer")
    p.add_argument("--period-ms", type=float, default=40.0, help="tick period")
    p.add_argument("--idle-timeout-s", type=float, default=60.0, help="give up without setpoints")
    p.add_argument("--iox-config", help="iceoryx2 TOML config file (default: built-in defaults)")
    p.add_argument("--prefix", help=f"iceoryx2 prefix (default: ${wire.PREFIX_ENV_VAR})")
    p.add_argument("--record", help="write 'seq joints' of every taken setpoint to this file")
    args = p.parse_args(argv)
    if args.period_ms <= 0 or args.idle_timeout_s <= 0:
        p.error("--period-ms and --idle-timeout-s must be above 0")
    return args


def refusal(sp, job):
    """Why ``sp`` (the next sequence number) is refused, or None."""
    if job is not None and sp.job_fingerprint != job:
        return f"setpoint of another job (fingerprint {sp.job_fingerprint:#018x}, running {job:#018x})"
    if sp.end_of_job not in (wire.FLAG_CLEAR, wire.FLAG_SET) or sp.stream_start not in (
        wire.FLAG_CLEAR,
        wire.FLAG_SET,
    ):
        return "malformed flag (end_of_job or stream_start not 0/1)"
    if sp.status != wire.ReachStatusCode.CONVERGED:
        try:
            return f"reach failed ({wire.ReachStatusCode(sp.status).name.lower()})"
        except ValueError:
            return f"unknown reach status code {sp.status}"
    for j, angle in enumerate(sp.joints):
        if not math.isfinite(angle):
            return f"joint {j + 1} is not a finite angle"
    return None


def main(argv):
    args = parse_args(argv)
    try:
        return run(args)
    except Exception as e:  # deburr_iox.ContractError, or an iceoryx2 error: say it, exit 1
        print(f"python controller: error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1


def run(args):
    config = deburr_iox.build_config(prefix=args.prefix, config_file=args.iox_config)
    node = deburr_iox.create_node(config, "python-controller")
    feedback = deburr_iox.feedback_publisher(deburr_iox.open_feedback_service(node, args.service))
    fb = wire.ControllerFeedback(
        last_consumed_seq=wire.NO_SEQ_CONSUMED,
        state=wire.ControllerState.WAITING,
        controller_id=os.getpid() & 0xFFFFFFFF,
    )
    # Layout v2 also says what the commanded motion has reached; here it is what was taken.
    has_executed = hasattr(wire.ControllerFeedback, "last_executed_seq")
    if has_executed:
        fb.last_executed_seq = wire.NO_SEQ_CONSUMED
    fb.publish_time_ns = time.monotonic_ns()
    # Feedback before the first setpoint can arrive: the planner then knows this controller
    # speaks, and reads every take from the feedback published before the next one.
    feedback.send_copy(fb)
    setpoints = deburr_iox.open_setpoint_service(node, args.service, args.lookahead)
    subscriber = deburr_iox.setpoint_subscriber(setpoints, args.lookahead)
    record = open(args.record, "w", encoding="ascii") if args.record else None
    period_ns = int(args.period_ms * 1e6)
    prefill_ticks = min(math.ceil(PREFILL_S * 1e9 / period_ns), args.lookahead // 2)
    idle_ticks = max(1, int(args.idle_timeout_s * 1e9 / period_ns))
    expected = None  # next seq, once started
    job = None
    first = last = None
    duplicates = idle = 0
    primed_at = None
    ending, status = None, 1
    start_ns = time.monotonic_ns()
    tick = 0
    while ending is None:
        deadline = start_ns + (tick + 1) * period_ns
        now = time.monotonic_ns()
        if now < deadline:
            time.sleep((deadline - now) / 1e9)
        elif now - deadline > period_ns:
            tick += (now - deadline) // period_ns  # overrun: skip whole periods, never burst
        taken = None
        want = True
        if expected is None:
            if subscriber.has_samples():
                primed_at = tick if primed_at is None else primed_at
                want = tick - primed_at >= prefill_ticks
            else:
                want = False
        while want:
            sp = deburr_iox.take(subscriber)
            if sp is None:
                break
            if expected is None and sp.stream_start != wire.FLAG_SET:
                duplicates += 1  # sent ahead of a planner's (re)start: it sends it again
                continue
            if expected is not None and sp.seq < expected:
                duplicates += 1  # already taken (a restarted planner re-sends)
                continue
            if expected is not None and sp.seq > expected:
                ending = f"gap: expected seq {expected}, got {sp.seq}"
                break
            why = refusal(sp, job)
            if why is not None:
                planner_ended = sp.end_of_job == wire.FLAG_SET and sp.status != wire.ReachStatusCode.CONVERGED
                ending = f"{'the planner ended the job' if planner_ended else 'refused'} at seq {sp.seq}: {why}"
                if planner_ended:
                    fb.state = wire.ControllerState.FINISHED
                break
            taken = sp
            break
        if taken is not None:
            expected, job, last = taken.seq + 1, taken.job_fingerprint, taken.seq
            first = taken.seq if first is None else first
            fb.last_consumed_seq = taken.seq
            if has_executed:
                fb.last_executed_seq = taken.seq
            fb.consumed += 1
            fb.job_fingerprint = taken.job_fingerprint
            if record:
                record.write(f"{taken.seq} " + "".join(f"{a:5.9f} " for a in taken.joints) + "\n")
                record.flush()
            if taken.end_of_job == wire.FLAG_SET:
                ending, status = "finished: the end-of-job setpoint was taken", 0
        started = expected is not None
        underrun = started and taken is None and ending is None
        fb.underruns += underrun
        idle = 0 if taken is not None else idle + 1
        if ending is None and idle >= idle_ticks:
            ending = f"no setpoint for {args.idle_timeout_s} s ({'holding' if started else 'never started'})"
        if status == 0:
            fb.state = wire.ControllerState.FINISHED
        elif ending is not None and fb.state != wire.ControllerState.FINISHED:
            fb.state = wire.ControllerState.HOLDING
        elif ending is None:
            fb.state = (
                wire.ControllerState.HOLDING
                if underrun
                else wire.ControllerState.RUNNING
                if started
                else wire.ControllerState.WAITING
            )
        fb.tick = tick
        fb.publish_time_ns = time.monotonic_ns()
        feedback.send_copy(fb)  # every tick, the last one included
        tick += 1
    if record:
        record.close()
    total = taken.total_rows if taken is not None else None
    span = f"seq {first} .. {last}" if first is not None else "nothing"
    print(
        f"python controller: {ending}; consumed {fb.consumed} ({span})"
        + (f" of {total}" if total is not None else "")
        + f", duplicates {duplicates}, underruns {fb.underruns}"
    )
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
