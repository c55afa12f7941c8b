"""The course's NXC programs (nxc/): compiled by the real nbc, run by the NXT virtual machine.

Without nbc the recompile test is skipped; without ``nxtsim.vm`` the tests that run a program are
skipped; without GNU Octave the Octave test is skipped. The checked-in .rxe files are what runs.
"""

import importlib.util
import re
import shutil
import struct
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers import cli
from scipy.stats import fisher_exact

from nxtsim.learning.fixedpoint import FP_DEFAULT
from nxtsim.learning.policy import policy_matches
from nxtsim.learning.qlearning import Learner
from nxtsim.runner.octave_log import read_octave_log
from nxtsim.runner.run import run_controller

ROOT = Path(__file__).resolve().parents[2]
NXC = ROOT / "nxc"
PROGRAMS = ("wander1", "wander2", "wander3")
HAVE_VM = importlib.util.find_spec("nxtsim.vm") is not None
needs_vm = pytest.mark.skipif(not HAVE_VM, reason="needs nxtsim.vm (the NXT virtual machine)")
needs_nbc = pytest.mark.skipif(
    shutil.which("nbc") is None, reason="needs nbc (apt-get install nbc)"
)
TABLE5 = ({4}, {3}, {2}, {2, 3})  # wander-1's learned policy on the robot (paper Table 5)
# the strategy column of the step record (nxc/qlearning.nxh)
BY_POLICY, BY_EXPLORATION, BY_LEAST_EXPLORED, BY_EXPLOIT_BUTTON = 0, 1, 2, 3

# the firmware 1.29 opcodes (standard firmware: 0x00-0x35) and syscalls 0-33, by number
OPCODES = (
    "ADD SUB NEG MUL DIV MOD AND OR XOR NOT CMNT LSL LSR ASL ASR ROTL ROTR CMP TST CMPSET TSTSET "
    "INDEX REPLACE ARRSIZE ARRBUILD ARRSUBSET ARRINIT MOV SET FLATTEN UNFLATTEN NUMTOSTRING "
    "STRINGTONUM STRCAT STRSUBSET STRTOBYTEARR BYTEARRTOSTR JMP BRCMP BRTST SYSCALL STOP FINCLUMP "
    "FINCLUMPIMMED ACQUIRE RELEASE SUBCALL SUBRET SETIN SETOUT GETIN GETOUT WAIT GETTICK"
).split()
SHORT_OPCODES = ("MOV", "ACQUIRE", "RELEASE", "SUBCALL")  # bit 11 set: the op in bits 10-8
SYSCALLS = (
    "FileOpenRead FileOpenWrite FileOpenAppend FileRead FileWrite FileClose FileResolveHandle "
    "FileRename FileDelete SoundPlayFile SoundPlayTone SoundGetState SoundSetState DrawText "
    "DrawPoint DrawLine DrawCircle DrawRect DrawGraphic SetScreenMode ReadButton CommLSWrite "
    "CommLSRead CommLSCheckStatus RandomNumber GetStartTick MessageWrite MessageRead "
    "CommBTCheckStatus CommBTWrite CommBTRead KeepAlive IOMapRead IOMapWrite"
).split()


def instructions(rxe: Path) -> tuple[set[str], set[str]]:
    """The opcode and syscall names in an .rxe's code words (the code is the file's last part)."""
    data = rxe.read_bytes()
    assert data[:14] == b"MindstormsNXT\x00", f"{rxe}: not an NXT executable"
    n_words = struct.unpack_from("<H", data, 36)[0]
    code = struct.unpack(f"<{n_words}H", data[len(data) - 2 * n_words :])
    ops, syscalls = set(), set()
    i = 0
    while i < n_words:
        word = code[i]
        size = code[i + 1] if word >> 12 == 0xE else word >> 12  # bytes, 0xE: in the next word
        assert size >= 2 and size % 2 == 0, f"{rxe}: bad instruction size at word {i}"
        if word & 0x0800:
            ops.add(SHORT_OPCODES[(word >> 8) & 7])
        else:
            assert word & 0xFF < len(OPCODES), f"{rxe}: opcode {word & 0xFF:#x} at word {i}"
            ops.add(OPCODES[word & 0xFF])
            if OPCODES[word & 0xFF] == "SYSCALL":
                assert code[i + 1] < len(SYSCALLS), f"{rxe}: syscall {code[i + 1]} at word {i}"
                syscalls.add(SYSCALLS[code[i + 1]])
        i += size // 2
    assert i == n_words, f"{rxe}: the last instruction runs past the code"
    return ops, syscalls


@pytest.mark.slow
# ----------------------------------------------------------------------------- no VM needed
@needs_nbc
@pytest.mark.parametrize("name", PROGRAMS)
def test_checked_in_rxe_is_what_nbc_compiles(tmp_path, name):
    """nbc's output is deterministic (no date nor path inside), so the bytes must be equal."""
    out = tmp_path / f"{name}.rxe"
    proc = subprocess.run(
        ["nbc", "-sm-", f"-I={NXC}", f"-O={out}", str(NXC / f"{name}.nxc")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert out.read_bytes() == (NXC / f"{name}.rxe").read_bytes(), (
        f"nxc/{name}.rxe is stale: run `nbc -O=nxc/{name}.rxe nxc/{name}.nxc` and commit it"
    )


@pytest.mark.parametrize("name", PROGRAMS)
def test_programs_use_standard_firmware_and_the_documented_instructions(name):
    ops, syscalls = instructions(NXC / f"{name}.rxe")
    doc = (ROOT / "docs" / "nxc.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"`([A-Za-z]+)`", doc))
    assert ops <= listed, f"opcodes of {name}.rxe missing from docs/nxc.md: {ops - listed}"
    assert syscalls <= listed, f"syscalls of {name}.rxe missing from docs: {syscalls - listed}"
    assert {"DIV", "MUL", "INDEX", "REPLACE", "WAIT", "SETOUT", "GETOUT", "STOP"} <= ops
    assert {"RandomNumber", "FileWrite", "DrawText", "ReadButton", "SoundPlayTone"} <= syscalls
    sonar = {"CommLSWrite", "CommLSCheckStatus", "CommLSRead"}
    assert (sonar <= syscalls) == (name != "wander1")  # wander-1 does not use the sonar


# ----------------------------------------------------------------------------- the VM runs them
def run_program(name: str, out: Path, seed: int, buttons: str | None = None) -> Path:
    """``nxtsim run nxc/NAME.rxe`` (600 s of brick time at most); returns the brick's files."""
    args = ["--arena", "A", "--seed", str(seed), "--out", str(out)]
    args += ["--time-limit", "600", "--no-plots"]  # the plots are not what these tests look at
    proc = cli("run", str(NXC / f"{name}.rxe"), *args, *(["--buttons", buttons] if buttons else []))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / "brick"


def read_steps(path: Path) -> np.ndarray:
    """The program's per-step record: rows of s, a, sp, R_FP, strategy."""
    rows = np.loadtxt(path, comments="%", dtype=np.int64, ndmin=2)
    assert rows.shape[1] == 5, f"{path}: expected 5 columns, got {rows.shape[1]}"
    return rows


def replay(rows: np.ndarray, n_states: int = 4, n_actions: int = 4) -> Learner:
    """The Python fixed-point learner fed the program's own (s, a, s', R) sequence.

    On the way it checks each step's choice against the learner's state at that step: the
    policy's action (strategies 0 and 3) or the least-explored action, lowest on a tie (2).
    """
    learner = Learner(n_states, n_actions, alpha=0.02, gamma=0.9, arithmetic="fixed")
    for step, (s, a, sp, r_fp, strategy) in enumerate(rows.tolist(), 1):
        if strategy in (BY_POLICY, BY_EXPLOIT_BUTTON):
            assert a == learner.policy[s - 1], f"step {step}: a{a} is not the policy's action"
        elif strategy == BY_LEAST_EXPLORED:
            least = int(np.argmin(learner.exploration_counts[s - 1])) + 1
            assert a == least, f"step {step}: a{a} is not the least-explored action a{least}"
        if strategy != BY_EXPLOIT_BUTTON:
            learner.update(s, a, r_fp / FP_DEFAULT, sp)
    return learner


@pytest.fixture(scope="module")
def wander1_run(tmp_path_factory):
    """One full wander-1 run on the virtual brick: 2000 steps of 250 ms fit in 600 s."""
    if not HAVE_VM:
        pytest.skip("needs nxtsim.vm (the NXT virtual machine)")
    brick = run_program("wander1", tmp_path_factory.mktemp("nxc1"), seed=0)
    return brick / "wander1.log", read_steps(brick / "wander1.txt")


@pytest.mark.slow
@needs_vm
def test_replay_through_the_python_learner_gives_the_same_q_bit_for_bit(wander1_run):
    log_path, rows = wander1_run
    log = read_octave_log(log_path)
    assert len(rows) == log["STEPS_DONE"] == 2000
    assert (rows[1:, 0] == rows[:-1, 2]).all(), "each step starts where the last one ended"
    assert set(rows[:, 3].tolist()) <= {10000, 1000, 0, -2000, -7000}  # Table 2 x FP
    assert set(rows[:, 4].tolist()) <= {BY_POLICY, BY_EXPLORATION}  # no button, no least-explored
    learner = replay(rows)
    np.testing.assert_array_equal(log["Q_FP"], learner.q_raw)
    np.testing.assert_array_equal(log["V_FP"], learner.v_raw)
    np.testing.assert_array_equal(log["Policy"], learner.policy)
    np.testing.assert_array_equal(log["exploration"], learner.exploration_counts)
    np.testing.assert_array_equal(log["frequentist_data"], learner.frequentist_counts)
    np.testing.assert_array_equal(log["Q"], learner.q)  # the decimals are Q_FP / FP exactly


@pytest.mark.slow
@needs_vm
@pytest.mark.parametrize(("name", "n_states", "n_actions"), [("wander2", 5, 4), ("wander3", 16, 9)])
def test_sonar_tasks_replay_bit_for_bit(tmp_path, name, n_states, n_actions):
    brick = run_program(name, tmp_path, seed=0, buttons="100:enter")  # ~350 steps
    rows = read_steps(brick / f"{name}.txt")
    log = read_octave_log(brick / f"{name}.log")
    assert len(rows) == log["STEPS_DONE"] > 300
    assert set(rows[:, 0].tolist()) <= set(range(1, n_states + 1))
    assert set(rows[:, 1].tolist()) <= set(range(1, n_actions + 1))
    expected = {BY_POLICY, BY_EXPLORATION} | ({BY_LEAST_EXPLORED} if name == "wander3" else set())
    assert set(rows[:, 4].tolist()) == expected  # wander-3 alone takes the least-explored action
    learner = replay(rows, n_states, n_actions)
    np.testing.assert_array_equal(log["Q_FP"], learner.q_raw)
    np.testing.assert_array_equal(log["Policy"], learner.policy)
    np.testing.assert_array_equal(log["frequentist_data"], learner.frequentist_counts)


@pytest.mark.slow
@needs_vm
@pytest.mark.skipif(shutil.which("octave-cli") is None, reason="needs GNU Octave (octave-cli)")
def test_octave_sources_the_log_the_program_writes(wander1_run):
    log_path, _ = wander1_run
    script = (
        f"source('{log_path}'); "
        "assert(isequal(size(Q), [N_STATES N_ACTIONS])); "
        "assert(isequal(size(frequentist_data), [N_STATES N_ACTIONS N_STATES])); "
        "assert(isequal(squeeze(sum(frequentist_data, 3)), exploration)); "
        "assert(max(abs(Q(:) - Q_FP(:) / FP)) < 1e-12); "
        "printf('%d ', Policy); printf('| %d\\n', sum(exploration(:)));"
    )
    proc = subprocess.run(
        ["octave-cli", "--no-gui", "--quiet", "--eval", script],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    log = read_octave_log(log_path)
    policy_text, total = proc.stdout.strip().split("|")
    assert [int(x) for x in policy_text.split()] == log["Policy"].tolist()
    assert int(total) == log["STEPS_DONE"]


@pytest.mark.slow
@needs_vm
def test_exploit_button_stops_learning_and_save_button_ends_the_run(tmp_path):
    brick = run_program("wander1", tmp_path, seed=1, buttons="60:right,90:enter")
    rows = read_steps(brick / "wander1.txt")
    log = read_octave_log(brick / "wander1.log")
    exploiting = rows[:, 4] == BY_EXPLOIT_BUTTON
    first = int(np.argmax(exploiting))
    # 60 s of steps of 250 ms plus the program's own time (a few ms), then 30 s more
    assert 220 <= first <= 241
    assert exploiting[first:].all() and 105 <= exploiting.sum() <= 121
    assert log["STEPS_DONE"] == first  # no learning while exploiting
    policy = replay(rows[:first]).policy
    greedy = np.array([policy[s - 1] for s in rows[first:, 0]])
    np.testing.assert_array_equal(rows[first:, 1], greedy)  # the current policy's actions
    np.testing.assert_array_equal(log["Q_FP"], replay(rows).q_raw)


@pytest.mark.slow
@needs_vm
def test_debug_button_pauses_after_each_step_until_the_next_press(tmp_path):
    brick = run_program("wander1", tmp_path, seed=2, buttons="30:left,40:left,60:enter")
    rows = read_steps(brick / "wander1.txt")
    # ~117 steps to the first press, then one step for the second press; running on for 30 s
    # more would have added ~117 steps
    assert 110 <= len(rows) <= 123
    assert read_octave_log(brick / "wander1.log")["STEPS_DONE"] == len(rows)


STAT_SEEDS = 20  # NXC runs on the VM
PYTHON_SEEDS = 60  # Python runs: cheap, so a sharper reference (seeds 0-19 alone are a lucky 15/20)
STAT_STEPS = 500  # steps compared (the policy is settled by then: median learned step ~100)
STAT_SAVE_AT = "140:enter"  # save and stop after 140 s of brick time: >= 500 steps of 250 ms


@pytest.mark.slow
@needs_vm
def test_policy_statistics_over_20_seeds_agree_with_the_python_wander1(tmp_path):
    """Table 5 after 500 steps: as often for the NXC program on the VM as for the Python task.

    The program's policy at step 500 is its own Q replayed (bit for bit, as checked here again).
    Random draws differ (the VM's Random is not numpy's), so the two counts are compared as two
    binomial samples (Fisher's exact test).
    """

    def nxc_match(seed: int) -> bool:
        brick = run_program("wander1", tmp_path / f"s{seed}", seed, buttons=STAT_SAVE_AT)
        rows = read_steps(brick / "wander1.txt")
        assert len(rows) >= STAT_STEPS, f"seed {seed}: only {len(rows)} steps were recorded"
        q_fp = read_octave_log(brick / "wander1.log")["Q_FP"]
        np.testing.assert_array_equal(q_fp, replay(rows).q_raw, err_msg=f"seed {seed}")
        return policy_matches(replay(rows[:STAT_STEPS]).policy.tolist(), TABLE5)

    with ThreadPoolExecutor(max_workers=2) as pool:
        nxc = sum(pool.map(nxc_match, range(STAT_SEEDS)))
    python = sum(
        run_controller(
            controller="wander-1", steps=STAT_STEPS, seed=seed, write_files=False, plots=False
        ).summary["expected_policy_match"]
        for seed in range(PYTHON_SEEDS)
    )
    table = [[nxc, STAT_SEEDS - nxc], [python, PYTHON_SEEDS - python]]
    p_value = fisher_exact(table).pvalue
    assert p_value > 0.01, (
        f"Table 5 in {nxc}/{STAT_SEEDS} NXC runs against {python}/{PYTHON_SEEDS} Python runs"
    )
