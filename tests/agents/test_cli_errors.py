"""User errors on the command line: one line on stderr, ``swarm-env: error: ...``, exit status 2.

Driven as a user drives it: a subprocess running ``swarm-env``'s entry point. The plain user
errors all run in one such subprocess (``_ERRORS_DRIVER``: for each command line, in its own empty
folder, ``main(argv)`` as ``sys.exit(main(argv))`` runs it, with file descriptor 2 sent to a file
of its own, so a traceback, a warning or a C-level message still shows as a second line), which
saves an interpreter start and a torch import per case. Missing extras are simulated by
blocking their import (``sys.modules[name] = None``) before the CLI runs, one subprocess each.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

RUN = "import sys\n{block}from agents.cli import main\nsys.exit(main({argv!r}))\n"


def swarm_env(*argv: str, block: tuple[str, ...] = (), cwd=None) -> subprocess.CompletedProcess:
    prelude = "".join(f"sys.modules[{m!r}] = None\n" for m in block)
    code = RUN.format(block=prelude, argv=list(argv))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=cwd)


#: runs every (argv, cwd, stderr path) of argv[1] (JSON) through agents.cli.main as the entry
#: point does (``sys.exit(main(argv))``: None -> 0, an uncaught exception -> its traceback and 1),
#: each with fd 2 on its own file; prints the exit statuses (JSON)
_ERRORS_DRIVER = """
import json, os, sys, traceback
from agents.cli import main

def run(argv):
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code
    except BaseException:
        traceback.print_exc()
        return 1
    if code is None:
        return 0
    if not isinstance(code, int):
        print(code, file=sys.stderr)
        return 1
    return code

codes = []
for argv, cwd, err_path in json.loads(sys.argv[1]):
    os.chdir(cwd)
    sys.stderr.flush()
    fd, saved = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), os.dup(2)
    os.dup2(fd, 2)
    try:
        codes.append(run(argv))
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(fd)
print(json.dumps(codes))
"""


def swarm_env_each(argvs: list[tuple[str, ...]], root: Path) -> list[subprocess.CompletedProcess]:
    """Every command line of ``argvs`` in one subprocess (``_ERRORS_DRIVER``), each in its own
    empty folder ``root/i/cwd``; one CompletedProcess per command line (its exit status and the
    whole of what it wrote to fd 2), whose ``args`` is that folder."""
    jobs = []
    for i, argv in enumerate(argvs):
        (root / str(i) / "cwd").mkdir(parents=True)
        jobs.append((list(argv), str(root / str(i) / "cwd"), str(root / str(i) / "stderr.txt")))
    proc = subprocess.run(
        [sys.executable, "-c", _ERRORS_DRIVER, json.dumps(jobs)], capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    codes = json.loads(proc.stdout.strip().splitlines()[-1])
    return [
        subprocess.CompletedProcess(cwd, code, "", Path(err).read_text())
        for (_, cwd, err), code in zip(jobs, codes, strict=True)
    ]


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("swarm-env") and ": error: " in lines[0]
    assert "Traceback" not in proc.stderr
    return lines[0]


USER_ERRORS = [
    (
        ("evaluate", "--scenario", "obstacle", "--seeds", "1"),
        "unknown scenario 'obstacle'; did you mean 'obstacles'?",
    ),
    (("evaluate", "--set", "radiuss=3", "--seeds", "1"), "did you mean 'radius'?"),
    (("evaluate", "--policy", "potential-feld", "--seeds", "1"), "did you mean 'potential-field'?"),
    (
        ("evaluate", "--policy", "runs/nothing/model.zip"),
        "no run folder or model file at runs/nothing/model.zip",
    ),
    (("evaluate", "--seeds", "0"), "--seeds must be >= 1"),
    (("evaluate", "--variant", "modifed"), "invalid choice: 'modifed'"),
    (("evaluate", "--set", "radius"), "--set expects key=value"),
    (("evaluate", "--set", "radius=1", "radius=2"), "'radius' is given twice"),
    (("render", "--scenario", "chanel", "--out", "x.gif"), "did you mean 'channel'?"),
    (("render", "--out", "x.avi"), "the animation formats are ['.gif', '.mp4']"),
    (("render", "--max-cycles", "2", "--set", "horizon=3"), "horizon"),
    (("frobnicate",), "invalid choice: 'frobnicate'"),
    (("train", "--algo", "dqn"), "swarm-env train: error: argument --algo: invalid choice: 'dqn'"),
    (("train", "--set", "radius"), "swarm-env train: error: argument --set: --set expects key=value"),
    (("reproduce", "--cases", "nope"), "swarm-env reproduce: error: argument --cases: invalid choice"),
    (("train", "--seed", "-1"), "seed must be an integer in [0, 2**32 - 1], got -1"),
    (("train", "--learning-rate", "nan"), "learning_rate must be a finite number > 0, got nan"),
    (("train", "--gamma", "0"), "gamma must be in (0, 1], got 0.0"),
    (("train", "--net-arch", "0,64"), "net_arch must be 1 to 8 layer sizes"),
    (("train", "--backend", "rlib"), "unknown backend 'rlib' (did you mean 'rllib'?)"),
    # a did-you-mean for every name a user types (issue 21, item 4)
    (("train", "--scenario", "convergance"), "unknown scenario 'convergance' (did you mean 'convergence'?)"),
    (("train", "--set", "shape=hexagone"), "unknown shape 'hexagone' (did you mean 'hexagon'?)"),
    (("train", "--set", "shap=pentagon"), "['shap'] (did you mean 'shape'?)"),
    (("evaluate", "--set", "shape=hexagone", "--seeds", "1"), "(did you mean 'hexagon'?)"),
    (("bench", "--tasks", "chater", "--quick"), "unknown task 'chater' (did you mean 'chatter'?)"),
    (("bench", "--arms", "pp", "--quick"), "unknown arm 'pp' (did you mean 'ppo'?)"),
]  # fmt: skip


@pytest.fixture(scope="module")
def user_error_runs(tmp_path_factory) -> dict[tuple[str, ...], subprocess.CompletedProcess]:
    """Every command line of ``USER_ERRORS`` run once, in one subprocess: argv -> its outcome."""
    argvs = [argv for argv, _ in USER_ERRORS]
    return dict(zip(argvs, swarm_env_each(argvs, tmp_path_factory.mktemp("user-errors")), strict=True))


@pytest.mark.parametrize(("argv", "expected"), USER_ERRORS)
def test_user_errors_are_one_line_with_exit_status_2(argv, expected, user_error_runs):
    proc = user_error_runs[argv]
    line = one_line_error(proc)
    assert expected in line
    assert not list(Path(proc.args).iterdir())  # nothing written


@pytest.mark.parametrize(
    ("argv", "block", "extra"),
    [
        (("render", "--max-cycles", "2", "--out", "x.gif"), ("PIL",), "viz"),
        (("train", "--timesteps", "10"), ("torch",), "rl"),
        (
            ("train", "--backend", "rllib", "--timesteps", "10"),
            ("torch", "ray"),
            "ray",
        ),  # the backend's extra first
    ],
)
def test_a_missing_extra_names_the_extra_in_both_spellings(argv, block, extra, tmp_path):
    line = one_line_error(swarm_env(*argv, block=block, cwd=tmp_path))
    assert f'pip install "swarm-formation-env[{extra}]"' in line
    assert f'pip install -e ".[{extra}]"' in line


def test_importing_the_sb3_bridge_without_sb3_says_which_extra():
    code = "import sys\nsys.modules['stable_baselines3'] = None\nfrom agents.sb3 import SwarmVecEnv\n"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert "MissingExtraError" in last and 'pip install "swarm-formation-env[rl]"' in last


def test_core_only_install_runs_the_readme_snippet_and_hints_at_the_rest(tmp_path):
    """With every extra blocked, the README's first Python snippet runs as written (its episode
    shortened to 5 steps), and the demo says what its figure would need instead of failing."""
    readme = Path(__file__).resolve().parents[2] / "README.md"
    snippet = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)[0]
    extras = (
        "matplotlib",
        "imageio",
        "PIL",
        "pygame",
        "torch",
        "stable_baselines3",
        "tensorboard",
        "tqdm",
        "rich",
    )
    code = (
        "import sys, functools\n"
        + "".join(f"sys.modules[{m!r}] = None\n" for m in extras)
        + "from swarm_env import formation_v1\n"
        + "formation_v1.parallel_env = functools.partial(formation_v1.parallel_env, max_cycles=5)\n"
        + snippet
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "'time': 0.25" in proc.stdout
    demo = swarm_env("render", "--max-cycles", "2", "--out", "x.gif", block=extras, cwd=tmp_path)
    assert 'pip install "swarm-formation-env[viz]"' in one_line_error(demo)
