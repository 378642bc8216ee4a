"""User models for the tests, loaded through ``[model] entry = "tests.study.models:NAME"``."""

import os

import numpy as np


def ishigami(inputs, a=7.0, b=0.1):
    """Ishigami function; analytic indices for a = 7, b = 0.1: S1 = (0.314, 0.442, 0), ST = (0.558, 0.442, 0.244)."""
    x1, x2, x3 = inputs["x1"], inputs["x2"], inputs["x3"]
    return {"y": np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)}


def counting(inputs):
    """Linear model that appends the number of samples of each call to the file named by GEARUQ_TEST_CALLS."""
    x = inputs["x1"]
    path = os.environ.get("GEARUQ_TEST_CALLS")
    if path:
        with open(path, "a") as f:
            f.write(" ".join(str(v) for v in x) + "\n")
    return {"y": 2.0 * x + inputs["x2"], "z": x * inputs["x2"]}


def flaky(inputs):
    """Raises when any x1 > 0.9 is in the batch; returns NaN for x1 < 0.05."""
    x = inputs["x1"]
    if np.any(x > 0.9):
        raise RuntimeError("x1 above 0.9 breaks this model")
    y = 2.0 * x + inputs["x2"]
    return {"y": np.where(x < 0.05, np.nan, y)}


def slow_counting(inputs):
    """As ``counting``, sleeping GEARUQ_TEST_DELAY seconds per call (so that kills land mid-run)."""
    import time

    time.sleep(float(os.environ.get("GEARUQ_TEST_DELAY", "0")))
    return counting(inputs)


def kills_its_worker_once(inputs):
    """Kills the Dask worker process that evaluates it the first time (marker file GEARUQ_TEST_MARK), then works."""
    import signal

    mark = os.environ["GEARUQ_TEST_MARK"]
    if not os.path.exists(mark):
        with open(mark, "w") as f:
            f.write(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": 2.0 * inputs["x1"] + inputs["x2"]}


def kills_its_worker_on_large_x1(inputs):
    """Kills its worker whenever the batch holds x1 > 0.95: that chunk is lost every time it is retried."""
    import signal

    if np.any(inputs["x1"] > 0.95):
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": 2.0 * inputs["x1"] + inputs["x2"]}


def interrupted_on_second_call(inputs):
    """Works once, then behaves as Ctrl-C (KeyboardInterrupt) on the next call in this process."""
    global _CALLS
    _CALLS = globals().get("_CALLS", 0) + 1
    if _CALLS == 2:
        raise KeyboardInterrupt
    return {"y": 2.0 * inputs["x1"] + inputs["x2"]}


def busy(inputs):
    """A fixed amount of numpy work per sample (about 2 ms): a model whose cost a pilot can measure."""
    x = inputs["x1"]
    grid = np.linspace(0.0, 1.0, 1000)
    y = np.zeros_like(x)
    for k in range(150):  # small temporaries: the cost is arithmetic, not memory traffic
        y += np.sin(np.outer(x + k, grid)).sum(axis=1) / grid.size
    return {"y": y + inputs["x2"], "z": y * x}


def fails_with_escapes(inputs):
    """Raises with terminal escape sequences in its message (a model's error text is not to be trusted)."""
    raise RuntimeError("\x1b[31mred\x1b[0m and a bell\x07 from the model")


def _count(inputs):
    """Append the batch size of this call to the file named by GEARUQ_TEST_CALLS (one line per call)."""
    path = os.environ.get("GEARUQ_TEST_CALLS")
    if path:
        with open(path, "a") as f:
            f.write(f"{len(next(iter(inputs.values())))}\n")


G_A = (0.0, 1.0, 4.5, 9.0, 99.0)


def gfunction(inputs):
    """Sobol's G-function with a = (0, 1, 4.5, 9, 99) over x1..x5 ~ U(0, 1); counts its calls."""
    _count(inputs)
    y = np.ones(len(inputs["x1"]))
    for i, a in enumerate(G_A, start=1):
        y = y * (np.abs(4.0 * inputs[f"x{i}"] - 2.0) + a) / (1.0 + a)
    return {"y": y}


def counted_ishigami(inputs, a=7.0, b=0.1):
    """The Ishigami function, counting its calls."""
    _count(inputs)
    return ishigami(inputs, a, b)


def linear_sum(inputs):
    """y = x1 + x2 + x3 (the closed form of grouped indices with dependent inputs); also its log and a value that
    can be <= 0 for the transform tests."""
    y = inputs["x1"] + inputs["x2"] + inputs["x3"]
    return {"y": y, "e": np.exp(y)}
