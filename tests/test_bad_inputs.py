"""Every case of tests/bad_inputs.py against both masters, cosim-master and the Python runner: each is
refused before a run starts, with the expected message on standard error and no traceback, a non-zero
exit, nothing written outside the run's folders, and no temporary folder left behind."""

import os
import subprocess
import sys

import pytest

from bad_inputs import CASES, ROOT

MASTER = ROOT / "target" / "release" / "cosim-master"


def run_in_scratch(command, tmp_path, timeout=300):
    """The command with a temporary folder of its own (TMPDIR), to see what it leaves there."""
    scratch = tmp_path / "tmp"
    scratch.mkdir(exist_ok=True)
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ, TMPDIR=str(scratch)))
    return done, scratch


def commands(ssp, case, out):
    # A case may name its own --out.
    output = [] if "--out" in case.arguments else ["--out", str(out)]
    return {
        "native": [str(MASTER), "--ssp", str(ssp), *output, *case.arguments],
        "python": [sys.executable, "-m", "cosim.closed_loop", "--ssp", str(ssp), *output, *case.arguments],
    }


@pytest.mark.parametrize("master", ["native", "python"])
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_a_bad_input_is_refused_by_name_and_leaves_nothing(case, master, tmp_path):
    made = tmp_path / "made"
    made.mkdir()
    ssp = case.build(made) if case.build else ROOT / "dist" / "GyroscopeLoop.ssp"
    (tmp_path / "tmp").mkdir()
    out = tmp_path / "run.csv"
    before = sorted(p.name for p in tmp_path.iterdir())
    done, scratch = run_in_scratch(commands(ssp, case, out)[master], tmp_path)
    said = done.stderr
    assert done.returncode != 0, said[-2000:]
    assert getattr(case, master) in said, said[-2000:]
    assert "Traceback" not in said and "panicked" not in said, said[-2000:]
    assert list(scratch.iterdir()) == [], "no temporary folder is left"
    assert not out.exists(), "a refused run writes no trace"
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "nothing is written beside the run"
    assert not (made / "evil.txt").exists() and not (tmp_path / "evil.txt").exists()


SWEEP_CASES = [
    (["robustness", "--stop", "0"], "0 is not positive"),
    (["robustness", "--stop", "-1"], "-1 is not positive"),
    (["robustness", "--stop", "nan"], "nan is not finite"),
    (["robustness", "--workers", "0"], "0 is less than 1"),
    (["robustness", "--workers", "-1"], "-1 is less than 1"),
    (["robustness", "--runs", "0"], "0 is less than 1"),
    (["robustness", "--tolerance", "5"], "5 is not below 1"),
    (["robustness", "--omega-range", "0.2:0.1"], "LOW is above HIGH"),
    (["gains", "--refine", "-1"], "-1 is less than 0"),
    (["gains", "--range", "gamma=-1:10"], "LOW must be positive"),
    (["gains", "--range", "gama=1:10"], "'gama' is none of the gains"),
    (["robustness", "--out", "/nonexistent/folder/r.parquet"], "the folder /nonexistent/folder does not exist"),
]


def sweep_command(arguments, tmp_path):
    study, rest = arguments[0], arguments[1:]
    command = [sys.executable, "-m", "cosim.sweep", study, "--runs", "1", "--seed", "1", "--stop", "0.01"]
    if "--workers" not in rest:
        command.append("--serial")
    if "--out" not in rest:
        command += ["--out", str(tmp_path / "r.parquet")]
    return command + rest


@pytest.mark.parametrize("arguments, said", SWEEP_CASES, ids=[" ".join(a) for a, _ in SWEEP_CASES])
def test_the_sweep_command_line_refuses_bad_values(arguments, said, tmp_path):
    done, scratch = run_in_scratch(sweep_command(arguments, tmp_path), tmp_path)
    assert done.returncode == 2 and said in done.stderr and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert list(scratch.iterdir()) == [] and not (tmp_path / "r.parquet").exists()


def test_a_sweep_scheduler_that_does_not_answer_is_named(tmp_path):
    # Port 9 on loopback: nothing listens there.
    command = sweep_command(["robustness"], tmp_path)
    command.remove("--serial")
    done = subprocess.run(command + ["--scheduler", "tcp://127.0.0.1:9"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1, done.stderr[-2000:]
    assert "cannot reach a Dask scheduler at tcp://127.0.0.1:9 within 10 s" in done.stderr, done.stderr[-2000:]
    assert "Traceback" not in done.stderr


def test_a_sweep_whose_every_run_failed_exits_non_zero(tmp_path):
    """Every run refused by the controller (a parameter set with mu = 9, outside its range): the table is
    written, the exit status says the sweep did nothing, and no payload folder is left."""
    from bad_inputs import _added
    ssp = _added(("resources/broken.ssv", 0o100644, b'<?xml version="1.0" encoding="UTF-8"?>\n'
                  b'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                  b'version="1.0" name="broken"><ssv:Parameters><ssv:Parameter name="controller.mu">'
                  b'<ssv:Real value="9"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>'))(tmp_path)
    command = sweep_command(["robustness", "--parameter-set", "broken", "--ssp", str(ssp)], tmp_path)
    done, scratch = run_in_scratch(command, tmp_path)
    assert done.returncode == 2, done.stderr[-2000:]
    assert "every run failed; the first: " in done.stderr and "mu" in done.stderr, done.stderr[-2000:]
    assert (tmp_path / "r.parquet").exists() and list(scratch.iterdir()) == []


@pytest.mark.parametrize("master", ["native", "python"])
def test_an_interrupted_run_leaves_no_folder(master, tmp_path):
    """SIGTERM in the middle of a long run: the process ends and removes every folder it made."""
    import signal
    import time
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    case = next(c for c in CASES if c.name == "a negative step")
    command = commands(ROOT / "dist" / "GyroscopeLoop.ssp", case, tmp_path / "run.csv")[master]
    command = command[: command.index("--step")] + ["--stop", "100"]
    process = subprocess.Popen(command, cwd=ROOT, env=dict(os.environ, TMPDIR=str(scratch)),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(scratch.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert any(scratch.iterdir()), "the run unpacked its FMUs"
    process.send_signal(signal.SIGTERM)
    _, said = process.communicate(timeout=60)
    assert process.returncode != 0 and "Traceback" not in said, said[-2000:]
    assert list(scratch.iterdir()) == [], "no temporary folder is left"


def test_a_file_size_limit_is_an_error_that_cleans_up(tmp_path):
    """Killed by a file-size limit, cosim-master used to leave its unpacked FMUs behind: the limit is now
    the error of the write that reached it."""
    command = ["bash", "-c", f'ulimit -f 64; exec "{MASTER}" --ssp dist/GyroscopeLoop.ssp --stop 0.01']
    done, scratch = run_in_scratch(command, tmp_path, timeout=120)
    assert done.returncode == 1 and "cannot unpack" in done.stderr and "File too large" in done.stderr, done.stderr
    assert list(scratch.iterdir()) == []


def test_a_sweep_leaves_no_payload_folder(tmp_path):
    """The sweep's processes (the client and each Dask worker) remove the SSP and master they wrote."""
    done, scratch = run_in_scratch(sweep_command(["robustness", "--workers", "2"], tmp_path), tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    left = [p.name for p in scratch.iterdir() if p.name.startswith(("gyroscope-sweep-", "cosim-"))]
    assert left == [], left


@pytest.mark.parametrize("name", ["entry past the size limit", "an FMU's entry past the size limit"])
@pytest.mark.parametrize("master", ["native", "python"])
def test_the_size_limits_can_be_raised(master, name, tmp_path):
    """An archive with a 300 MiB entry (in the SSP, or in an FMU of it), refused by default, runs with
    --max-unpacked-mib 512."""
    case = next(c for c in CASES if c.name == name)
    made = tmp_path / "made"
    made.mkdir()
    command = commands(case.build(made), case, tmp_path / "run.csv")[master] + ["--max-unpacked-mib", "512"]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "run.csv").read_text().count("\n") == 102
