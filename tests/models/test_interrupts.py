"""Ctrl-C while the main thread waits for workers is raised where the wait checks for it, never inside a lock
(models.interrupts). Each case runs in a child process of its own: a SIGINT there is the real signal, with
Python's own handler in place, whatever the test runner does with SIGINT (a run started in the background
ignores it, and its children would inherit that)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from sas_rig.rig.emulator.launch import default_sigint


def _run(code: str, timeout: float = 120) -> str:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=default_sigint)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_a_ctrl_c_waits_for_the_check_a_second_one_does_not_and_the_handler_comes_back():
    out = _run("""
        import signal
        from sas_rig.models.interrupts import ctrl_c_at_safe_points

        with ctrl_c_at_safe_points() as check:
            signal.raise_signal(signal.SIGINT)
            print("after the first: still running")
            try:
                check()
            except KeyboardInterrupt:
                print("raised by check")
        with ctrl_c_at_safe_points() as check:
            signal.raise_signal(signal.SIGINT)
            try:
                signal.raise_signal(signal.SIGINT)
                print("the second was deferred too")
            except KeyboardInterrupt:
                print("the second raised at once")
        try:
            with ctrl_c_at_safe_points() as check:
                signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            print("an unchecked one raised at the end")
        print("handler back:", signal.getsignal(signal.SIGINT) is signal.default_int_handler)
    """)
    assert out.splitlines() == ["after the first: still running", "raised by check", "the second raised at once",
                                "an unchecked one raised at the end", "handler back: True"]


def test_a_handler_of_the_callers_own_is_left_in_place():
    out = _run("""
        import signal
        from sas_rig.models.interrupts import ctrl_c_at_safe_points

        seen = []
        mine = lambda signum, frame: seen.append(signum)
        signal.signal(signal.SIGINT, mine)
        with ctrl_c_at_safe_points() as check:
            signal.raise_signal(signal.SIGINT)
            check()
        print(seen == [signal.SIGINT], signal.getsignal(signal.SIGINT) is mine)
    """)
    assert out.split() == ["True", "True"]


def test_ctrl_c_during_a_thread_map_is_a_keyboard_interrupt_soon_not_a_lock_error():
    out = _run("""
        import signal, threading, time
        from sas_rig.models.identification.core.parallel import at_most, thread_map

        threading.Timer(0.3, signal.raise_signal, (signal.SIGINT,)).start()
        t0 = time.monotonic()
        try:  # jobs of milliseconds, as a fit's simulations: 400 of 20 ms on two threads take 4 s
            with at_most(2):
                thread_map(lambda s: time.sleep(s), [0.02] * 400)
        except KeyboardInterrupt:
            print("KeyboardInterrupt after", round(time.monotonic() - t0, 2))
    """)
    word, _, seconds = out.strip().rpartition(" ")
    assert word == "KeyboardInterrupt after", out
    assert float(seconds) < 3.0, out  # raised before the jobs end, not after (margin for a loaded machine)


def test_ctrl_c_during_a_forked_map_ends_its_workers():
    out = _run("""
        import multiprocessing, os, signal, threading, time
        from sas_rig.models.identification.core.parallel import forked_map

        threading.Timer(1.0, signal.raise_signal, (signal.SIGINT,)).start()
        t0 = time.monotonic()
        try:
            forked_map([lambda: time.sleep(60), lambda: time.sleep(60)], workers=2)
        except KeyboardInterrupt:
            print("KeyboardInterrupt after", round(time.monotonic() - t0, 1))
        print("workers left:", len(multiprocessing.active_children()))
    """)
    lines = out.splitlines()
    assert lines[0].startswith("KeyboardInterrupt after") and float(lines[0].split()[-1]) < 30, out
    assert lines[1] == "workers left: 0", out


def test_a_lock_error_raised_while_a_ctrl_c_was_handled_reaches_thread_maps_caller_as_the_ctrl_c():
    # what the main thread gets when a Ctrl-C falls inside Condition.wait's window: the lock's RuntimeError with
    # the KeyboardInterrupt as its context (made here by a job, the one place it can be made on demand)
    out = _run("""
        from sas_rig.models.identification.core.parallel import at_most, thread_map

        def job(k):
            if k == 1:
                try:
                    raise KeyboardInterrupt
                except KeyboardInterrupt:
                    raise RuntimeError("cannot release un-acquired lock")
            return k

        def other(k):
            raise RuntimeError("a job's own error")

        with at_most(2):
            try:
                thread_map(job, [0, 1])
            except KeyboardInterrupt:
                print("KeyboardInterrupt")
            try:
                thread_map(other, [0, 1])
            except RuntimeError as exc:
                print(exc)
    """)
    assert out.splitlines() == ["KeyboardInterrupt", "a job's own error"]


def test_a_block_inside_another_shares_its_flag_and_a_ctrl_c_in_a_weakref_callback_is_not_lost():
    # rig sweep wraps its whole run in one block and waits for tasks in another: the inner one must look at
    # the outer one's flag. Before, Python's own handler raised in a weakref callback, where the interrupter
    # prints "Exception ignored" and drops it: the study ran on to exit 0
    out = _run("""
        import signal, weakref
        from sas_rig.models.interrupts import ctrl_c_at_safe_points

        class Thing:
            pass

        with ctrl_c_at_safe_points() as outer:
            with ctrl_c_at_safe_points() as inner:
                print("shared:", inner is outer)
                t = Thing()
                ref = weakref.ref(t, lambda r: signal.raise_signal(signal.SIGINT))
                del t  # the callback runs here, the signal with it
                print("not raised in the callback")
                try:
                    inner()
                except KeyboardInterrupt:
                    print("raised by the inner check")
            print("inner left the handler:", signal.getsignal(signal.SIGINT) is not signal.default_int_handler)
        print("handler back:", signal.getsignal(signal.SIGINT) is signal.default_int_handler)
    """)
    assert out.splitlines() == ["shared: True", "not raised in the callback", "raised by the inner check",
                                "inner left the handler: True", "handler back: True"]
