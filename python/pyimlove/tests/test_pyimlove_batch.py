"""A model is loaded once per Registrar and reused; `register` shares one per process; the GIL is
released while a pair registers; `register_many` keeps the input order with one job, several
threads, or an executor (a local process pool standing in for a Dask or Ray cluster)."""

import multiprocessing
import threading
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from pyimlove_example import I, P, Q

import pyimlove


def test_the_model_is_loaded_once_and_reused(cli_report, arrays):
    reg = pyimlove.Registrar(threads=2)
    a = reg.register(P, Q, I)
    b = reg.register(*arrays)
    assert reg.loads == 1
    assert np.array_equal(a.T, b.T) and np.array_equal(a.T, np.array(cli_report["T"]))
    # the module-level shortcut keeps one registrar per (model, threads)
    assert pyimlove._registrar.shared_registrar() is pyimlove._registrar.shared_registrar(reg.model_dir, 2)


def test_the_gil_is_released_while_registering(registrar):
    done, ticks = threading.Event(), [0]
    worker = threading.Thread(target=lambda: (registrar.register(P, Q, I), done.set()))
    worker.start()
    t0 = time.perf_counter()
    while not done.is_set():
        ticks[0] += 1
        time.sleep(0.001)
    worker.join()
    # with the GIL held for the whole registration (about a second) this thread could not tick
    assert time.perf_counter() - t0 > 0.2 and ticks[0] >= 50, ticks


def test_register_many_keeps_the_order_and_returns_errors(registrar, cli_report, arrays, capsys):
    bad = (np.zeros((10, 3), np.float32), Q, I)
    out = registrar.register_many([(P, Q, I), bad, arrays], errors="return", progress=True)
    assert np.array_equal(out[0].T, np.array(cli_report["T"])) and np.array_equal(out[2].T, out[0].T)
    assert isinstance(out[1], pyimlove.ImloveError) and "P: bad point cloud" in str(out[1])
    assert "3/3" in capsys.readouterr().err  # tqdm's bar


def test_register_many_on_threads_gives_each_its_own_model(cli_report, arrays):
    reg = pyimlove.Registrar()
    out = reg.register_many([(P, Q, I), arrays], jobs=2, progress=False)
    assert [np.array_equal(r.T, np.array(cli_report["T"])) for r in out] == [True, True]
    assert reg.loads <= 2


def test_register_many_through_a_process_pool(registrar, cli_report, arrays):
    bad = (np.zeros((10, 3), np.float32), Q, I)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        out = registrar.register_many([(P, Q, I), arrays, bad], executor=pool, errors="return", progress=False)
    assert [np.array_equal(r.T, np.array(cli_report["T"])) for r in out[:2]] == [True, True]
    assert isinstance(out[2], pyimlove.ImloveError) and "P: bad point cloud" in str(out[2])
