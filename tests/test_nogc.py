"""The collector stays off while any real-time loop runs, and comes back as it was."""

import gc
import threading

from trotcli.nogc import gc_paused


def test_off_inside_and_restored_after():
    gc.enable()
    with gc_paused():
        assert not gc.isenabled()
        with gc_paused():  # nested (the runner inside a test that pauses it too)
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()


def test_overlapping_loops_in_threads_keep_it_off_until_the_last_ends():
    gc.enable()
    inside, release = threading.Event(), threading.Event()

    def loop():
        with gc_paused():
            inside.set()
            release.wait(5)

    t = threading.Thread(target=loop)
    with gc_paused():
        t.start()
        inside.wait(5)
    assert not gc.isenabled()  # the thread's loop is still running
    release.set()
    t.join(5)
    assert gc.isenabled()


def test_left_off_if_it_was_off():
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
