"""The GIL is released during pours, taps and advances; Ctrl-C stops a blocking call between
slices and leaves the simulation usable (and the run resumable bit for bit)."""

import os
import signal
import threading
import time

import pytest

import tapsim

# A pour of about a second on a quiet core (about 5 × 10⁶ trial moves).
BED = dict(particles=1200, box_x=8.0, box_z=8.0)


def test_python_runs_while_a_pour_runs():
    # If the pour held the GIL, this thread could not run a single bytecode until it returned.
    sim = tapsim.Mc(tapsim.McConfig(**BED, seed=1))
    worker = threading.Thread(target=sim.pour)
    worker.start()
    ticks_while_busy = 0
    while worker.is_alive():
        ticks_while_busy += 1
        time.sleep(0.001)
    worker.join()
    assert ticks_while_busy >= 20, f"only {ticks_while_busy} ticks while the pour ran"
    assert sim.measure().particles == BED["particles"]


def test_two_pours_on_two_threads_progress_at_the_same_time():
    # Each thread's own CPU clock, sampled every 0.02 s while both pours run: with the GIL held
    # through a pour, the second thread could not run at all until the first returned (its
    # clock would only tick by the microseconds of waiting for the GIL). Released, both clocks
    # advance in the same windows — on two cores, or time-sliced on one busy core.
    sims = [tapsim.Mc(tapsim.McConfig(**BED, seed=s)) for s in (1, 2)]
    threads = [threading.Thread(target=s.pour) for s in sims]
    for t in threads:
        t.start()
    samples = []
    try:
        # (a pour holding the GIL would starve this thread until it ended: OSError here)
        clocks = [time.pthread_getcpuclockid(t.ident) for t in threads]
        while all(t.is_alive() for t in threads):
            samples.append([time.clock_gettime(c) for c in clocks])
            time.sleep(0.02)
    except OSError:
        pass  # a thread ended before its clock was read
    for t in threads:
        t.join()
    together = sum(
        1 for a, b in zip(samples, samples[1:]) if b[0] - a[0] > 0.002 and b[1] - a[1] > 0.002
    )
    # A window counts when each clock advanced by a tenth of it or more; a quiet machine pours
    # this bed in about 0.3 s (≈ 15 windows), a busy one takes longer (more windows).
    assert together >= 3, f"both pours ran in only {together} of {len(samples) - 1} windows"


def _cpu_overlap(work):
    """Runs work(0) and work(1) on two threads: (Σ CPU time of the two threads) / wall time.
    Work that holds the GIL is serialized (≤ 1); work that releases it overlaps on two free
    cores (→ 2)."""
    cpu = [0.0, 0.0]

    def run(k):
        t0 = time.thread_time()
        work(k)
        cpu[k] = time.thread_time() - t0

    threads = [threading.Thread(target=run, args=(k,)) for k in (0, 1)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return sum(cpu) / (time.perf_counter() - t0)


def _pours(k):
    tapsim.Mc(tapsim.McConfig(**BED, seed=k + 1)).pour()


_DATA = os.urandom(1 << 20)


def _hashing(k):
    # hashlib releases the GIL for large buffers: the control of what this machine allows now.
    import hashlib

    for _ in range(150):
        hashlib.sha256(_DATA).digest()


@pytest.mark.skipif(
    len(os.sched_getaffinity(0)) < 2, reason="needs two cores to run two threads at once"
)
def test_two_threads_run_two_simulations_at_once():
    # Timing on a shared machine, made robust: the two pours' CPU times must overlap in wall
    # time (a held GIL gives a ratio ≤ 1), compared with a control that surely runs in parallel
    # measured just before. If even the control cannot overlap now (the machine is busy), the
    # test is skipped rather than guessed; the best of three attempts counts.
    attempts = []
    for _ in range(3):
        control = _cpu_overlap(_hashing)
        ours = _cpu_overlap(_pours)
        attempts.append((round(control, 2), round(ours, 2)))
        if control > 1.3 and ours > 1.2:
            return
    if max(c for c, _ in attempts) <= 1.3:
        pytest.skip(f"machine too busy to run two threads at once: (control, ours) {attempts}")
    assert False, f"(control, tapsim) CPU/wall ratios {attempts}: the two pours did not overlap"


def _interrupt_after(seconds):
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_ctrl_c_stops_a_pour_between_slices_and_the_run_resumes_bit_for_bit():
    config = tapsim.McConfig(**BED, seed=4)
    reference = tapsim.Mc(config)
    reference.pour()

    sim = tapsim.Mc(config)
    timer = _interrupt_after(0.05)
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.pour()
            # Pours take far longer than 0.05 s; wait for the signal if this one did not.
            time.sleep(10)
    finally:
        timer.cancel()
    assert sim.busy, "the pour ended although it was interrupted"
    assert 0 < sim.measure().trials < reference.measure().trials
    while not sim.advance(10**6).done:
        pass
    assert sim.state_hash == reference.state_hash


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_ctrl_c_stops_a_dmd_tap_and_cancel_leaves_it_usable(small_dmd):
    sim = tapsim.Dmd(small_dmd.replace(tap_rest=5.0))  # a tap of ~6 × 10⁵ steps
    sim.pour()
    timer = _interrupt_after(0.05)
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.tap()
            time.sleep(10)
    finally:
        timer.cancel()
    assert sim.busy
    sim.cancel()
    assert not sim.busy
    assert sim.tap(rest=0.01).outcome == "done"
