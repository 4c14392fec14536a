"""The isolating experiments of docs/results.md, run as the examples run them."""

from __future__ import annotations

import copy
import functools
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from torchrr.experiments.config import load_config
from torchrr.priors import step_response_times

ROOT = Path(__file__).resolve().parents[1]


def example(name: str):
    # The scripts import their shared helper (examples/_blocks.py) as python runs them.
    if str(ROOT / "examples") not in sys.path:
        sys.path.insert(0, str(ROOT / "examples"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def at_root(monkeypatch):
    # The examples read configs/ relative to the repository root, as the README runs them.
    monkeypatch.chdir(ROOT)


@pytest.mark.filterwarnings("ignore")
def test_mismatch_blow_up_needs_the_directions_below_the_rank(at_root, tmp_path):
    """Table 7.8's pattern: with every singular value kept, Lab. validation picks more latent
    variables than the lab data's rank and the field test explodes, for PCR and RR at
    m > 0 only; the shipped cutoff, SBTR and Real. validation stay at a few percent."""
    shipped, every = example("mismatch_rank_cutoff").both_runs(50.0, tmp_path)

    def test_defl(results, name):
        return results["cases"][name]["mffe"]["test"]["spring_defl"]

    for m in (2, 5, 10, 20):
        for regressor in ("PCR", "RR"):
            name = f"linear m={m} Lab. {regressor}"
            assert test_defl(shipped, name) < 10.0
            assert test_defl(every, name) > 1e4
    for name in ("linear m=0 Lab. PCR", "linear m=5 Lab. SBTR", "linear m=5 Real. PCR"):
        assert test_defl(every, name) < 10.0
    latent = every["cases"]["linear m=5 Lab. PCR"]["best"][0]["value"]
    assert latent > 275 + 4  # beyond s_w + 4 of the exact lab data


def test_nonoverlap_latent_cap_inverts_with_every_latent_variable(at_root, capsys):
    threads = torch.get_num_threads()
    try:
        example("nonoverlap_latent_cap").main()
    finally:
        torch.set_num_threads(threads)
    lines = [line for line in capsys.readouterr().out.splitlines() if "every latent" in line]
    assert len(lines) == 3
    for line in lines:
        scores = [float(v) for v in line.split(":")[-1].split("/")]
        assert max(scores) < 1e-6


def test_road_amplitude_refuses_an_unknown_block_before_computing(at_root):
    module = example("road_amplitude")
    with pytest.raises(SystemExit, match=r"unknown block\(s\) \['roads'\]; choose from"):
        module.main(["noise", "roads"])


@pytest.mark.filterwarnings("ignore")
def test_road_band_folds_into_strided_ada_only_above_ten_hertz(at_root):
    """The 16 ms cell of the 250 Hz stride study: its test z_A'' falls from 5.7 % to 1 % when
    the road stops at 10 Hz instead of 25 Hz."""
    threads = torch.get_num_threads()
    module = example("road_band")
    try:
        found = module.stride(cells=(module.CELLS[1],), bands=(2.5, 1.0))
    finally:
        torch.set_num_threads(threads)
    wide, cut = found["ada_stride linear s=4", 2.5], found["ada_stride linear s=4", 1.0]
    assert wide["sprung_acc"] > 4.0 and cut["sprung_acc"] < 1.5
    assert cut["spring_defl"] < wide["spring_defl"]


@pytest.mark.filterwarnings("ignore")
def test_noise_draw_linear_reconstruction_reproduces_its_own_recording_noise(at_root):
    """Table 7.3's lower z_A'': the linear 250 Hz cell scores below the noise floor against
    the recording it was reconstructed from, and above it against an independent draw."""
    threads = torch.get_num_threads()
    module = example("noise_draw")
    try:
        found = module.main(["linear"], cases=["linear eta=2 SBTR"])["linear eta=2 SBTR"]
    finally:
        torch.set_num_threads(threads)
    floor = found["floor"][0]
    assert found["same"][0] < floor < found["other"][0]
    assert found["clean"][0] < found["same"][0]
    with pytest.raises(SystemExit, match=r"unknown car\(s\) \['truck'\]"):
        module.main(["truck"])


def test_dissertation_cells_snap_to_the_study_grid_and_refuse_unknown_blocks(at_root):
    module = example("dissertation_cells")
    # Table 7.13's printed 4.47 s is the 19th value of the 50-value grid, 1565 samples at 350 Hz.
    assert round(module.on_grid(4.47) * 350.0) == 1565
    assert module.on_grid(12.0) == pytest.approx(12.0)
    assert module.on_grid(0.1) == pytest.approx(0.1)
    # Table 5.10's grid (25 values in [0.1, 6] s) at 1 kHz: the max_overlap block's windows.
    grid = {"stop": 6.0, "num": 25}
    assert [round(module.on_grid(t, **grid) * 1000.0) for t in (3.54, 4.28)] == [3542, 4279]
    with pytest.raises(SystemExit, match=r"unknown block\(s\) \['roads'\]; choose from"):
        module.main(["fir", "roads"])
    # The dissertation's alpha read as squared units and as eq. 3.23's singular-value units.
    ridge = torch.nn.Identity()
    squared, printed = module.theirs(7.04, ridge, 6.81e-5)
    assert squared[3] == pytest.approx(6.81e-5**0.5) and printed[3] == 6.81e-5
    assert squared[1:3] == printed[1:3] == (7.04, ridge)


@pytest.mark.filterwarnings("ignore")
def test_road_band_leaves_the_middle_merge_where_it_is(at_root):
    """Unlike strided ADA, the 50 Hz max-overlap Middle cell hardly moves when the road
    stops at 5 Hz instead of 25 Hz (docs/results.md, the merges other than ADA)."""
    module = example("road_band")
    middle = next(c for c in module.MERGE_CELLS if c.case == "Middle" and c.rate == 50.0)
    found = module.cells_on_bands((middle,), bands=(2.5, 0.5))
    wide, cut = found["max_overlap Middle", 2.5], found["max_overlap Middle", 0.5]
    for sensor in ("sprung_acc", "spring_defl"):
        assert 0.8 < cut[sensor] / wide[sensor] < 1.25


def test_fit_cell_clamps_a_latent_count_to_the_refit_rank_and_leaves_alpha_alone(at_root):
    """A cell's L above what the refit keeps is clamped, as the runner's refit clamps it;
    a ridge cell's alpha, however large, is not a latent count."""
    from torchrr.nn import SBTR, Ridge

    module = example("road_band")
    middle = module.Cell("configs/max_overlap.yaml", "Middle", 50.0, 6.0, 300, SBTR(), 10**6)
    fitted = module.fit_cell(middle)
    assert fitted.model.map.n_components == fitted.path.path.max_components_ <= 300
    ridge = middle._replace(regressor=Ridge(), value=1e6)
    assert module.fit_cell(ridge).model.map.alpha == 1e6


@pytest.mark.filterwarnings("ignore")
def test_window_offsets_account_for_the_whole_middle_merge_error(at_root):
    """The 50 Hz max-overlap Middle cell: each window's guessed offset and ramp, which its
    responses cannot determine, carry its whole output error on the road; corrected, the
    error falls by an order of magnitude (docs/results.md, the merges other than ADA)."""
    module = example("window_offsets")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    found = module.merges(cells=(middle,))["Middle"]
    model, corrected, only, zero = (found[middle.value, "test", d] for d in module.DRIVES)
    for k in range(2):
        assert model[k] > 5.0 and corrected[k] < 0.1 * model[k]
        assert only[k] == pytest.approx(model[k], rel=0.05)
        assert corrected[k] < zero[k] < model[k]  # the map's guesses are worse than none
    # The premise: the response windows span s_w + 2 directions (4 states, less offset and ramp).
    from torchrr.nn import PCR

    fitted = module.fit_cell(middle._replace(regressor=PCR(), value=middle.size))
    assert fitted.path.max_components == middle.size + 2


@pytest.mark.filterwarnings("ignore")
def test_window_offsets_carry_the_whole_integrated_velocity_error(at_root):
    """The 50 Hz noise-free ADA velocity cell of Table 5.18: each window's guessed drive
    offset, which integrated accelerations cannot see, is its whole output error
    (docs/results.md, integration)."""
    module = example("window_offsets")
    cell = next(c for c in module.INTEGRATION_CELLS if c.case == "Velocity: ADA")
    found = module.split_scores(cell, sets=("train", "test"), degree=0)
    for name in ("train", "test"):
        model, corrected, only, _ = (found[cell.value, name, d] for d in module.DRIVES)
        assert model[0] > 1.0 and corrected[0] < 0.05 * model[0]
        assert only[0] == pytest.approx(model[0], rel=0.05)


@pytest.mark.filterwarnings("ignore")
def test_split_scores_of_a_fitted_cell_are_those_of_its_own_fit(at_root):
    """A cell fitted beforehand (``road_amplitude.stride_2ms_1khz`` fits its large cell once
    for the split and the road amplitude) splits as ``split_scores`` splits its own fit;
    a fit of another window, or one given beside an edit or a redraw, is refused."""
    module = example("window_offsets")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    fitted = module.fit_cell(middle)
    own = module.split_scores(middle, sets=("test",))
    given = module.split_scores(middle, sets=("test",), fitted=fitted)
    assert given.keys() == own.keys() and len(own) == len(module.DRIVES)
    for key, scores in own.items():
        assert given[key] == pytest.approx(scores, rel=1e-12)
    with pytest.raises(ValueError, match="give edit and the redraw"):
        module.split_scores(middle, fitted=fitted, signal_seed_offset=1)
    with pytest.raises(ValueError, match="samples at stride"):
        module.split_scores(middle._replace(size=middle.size - 1), fitted=fitted)


def test_nonlinear_stride_2ms_side_cell_is_a_cell_of_the_full_case(at_root):
    """The 2 ms cell of ``road_amplitude.stride_2ms_1khz`` is one that ``ada_stride_nonlinear
    --full``'s 2 ms case can choose on the side run's three windows (the grid's 21st to 23rd,
    the last Table 5.16's 5.51 s): its stride, a window of that grid, the dead time of the
    side run's longest window, and L <= the side run's L_max, the window's samples."""
    from torchrr.experiments.config import window_lengths
    from torchrr.experiments.runner import window_samples

    cell = example("window_offsets").NONLINEAR_STRIDE_2MS_SIDE_CELL
    run = load_config("configs/ada_stride_nonlinear.yaml", full=True)["runs"][cell.case]
    side = window_lengths(run["grid"]["window_lengths"])[20:23]
    assert cell.rate is None and float(run["rig"]["fs"]) == 1000.0
    assert run["grid"]["strides"] == [cell.stride] == [2]
    assert run["grid"]["decomposition"] == "svd"
    assert cell.size == window_samples(side, 1000.0)[0] == 5017
    assert cell.longest == pytest.approx(max(side))
    assert window_samples([cell.longest], 1000.0) == [5508]
    record = round(float(run["signals"]["train"]["duration"]) * 1000.0)  # unpadded
    assert 0 < cell.value <= min(cell.size, (record - cell.size) // cell.stride + 1)


@pytest.mark.filterwarnings("ignore")
def test_integration_cutoff_drops_the_displacement_content(at_root):
    """The 250 Hz noise-free ADA displacement cell of Table 5.18, fitted by the SVD: at the
    latent count the rtol = 1e-5 cutoff leaves (592), the unsprung displacement misses by
    percents on training; with every latent variable (824) it is below 0.1 % on all three
    records (docs/results.md, integration)."""
    module = example("integration_cutoff")
    cell = module.CELL_250HZ._replace(regressor=module.SBTR())
    found = module.latent_scores(cell, "SVD", (1.0,))
    assert sorted({value for value, _ in found}) == [592, 824]
    assert found[592, "train"][1] > 2.0
    for name in module.SETS:
        assert max(found[824, name]) < 0.1 < found[592, name][1]


@pytest.mark.filterwarnings("ignore")
def test_refit_on_one_joined_record_leaves_the_middle_merge_gap(at_root):
    """Training and validation joined into one record before windowing move the 50 Hz
    Middle cell's road error by under a quarter, in either order, and leave it above 1.5
    times Table 5.11 (docs/results.md, note (e))."""
    module = example("window_offsets")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    found = module.concatenated(cells=(middle,))["Middle"]
    apart = found["two records"]
    for label in ("train+val", "val+train"):
        for k, table_5_11 in enumerate((4.94, 3.75)):
            assert found[label][k] != pytest.approx(apart[k], rel=1e-6)  # the refit differs
            assert found[label][k] == pytest.approx(apart[k], rel=0.25)
            assert found[label][k] > 1.5 * table_5_11


@pytest.mark.filterwarnings("ignore")
def test_joint_draws_road_error_follows_validation_error(at_root, capsys):
    """The 50 Hz Middle cells on redraws of all three records: the road multiplies every
    draw's validation error by more than one and less than four, and a draw that validates
    better does better on the road (docs/results.md, note (e))."""
    module = example("window_offsets")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    spring = next(c for c in module.NONMINIMUM_DRAW_CELLS if c.case.endswith("Middle"))
    found = module.joint_draws((middle, spring), draws=6)
    scores = found["Middle (300 samples)"]
    assert scores.shape == (6, 4)
    shipped = torch.tensor([3.51, 3.05, 9.30, 7.17], dtype=torch.float64)
    assert (scores - shipped).abs().amin(1).gt(0.01).all()  # every record redrawn
    ratio = scores[:, 2:] / scores[:, :2]
    assert ratio.gt(1.2).all() and ratio.lt(4.0).all()
    logs = scores.log()
    for k in range(2):
        assert torch.corrcoef(torch.stack([logs[:, k], logs[:, 2 + k]]))[0, 1] > 0.3
    single = found["Spring disp.: Middle (300 samples)"]  # the spring deflection alone
    assert single.shape == (6, 2)
    assert single[:, 1].div(single[:, 0]).gt(1.2).all()
    out = capsys.readouterr().out
    assert "Table 5.11 val 2.71 / 1.97" in out and "Table 5.21 val 1.96, test 3.93" in out
    assert "every 300-sample cell (Middle, Spring disp.: Middle) is within 1.5 times" in out


def test_selection_draws_refit_the_chosen_cell_as_the_runner_does(at_root, capsys):
    """Whole First cases of the 50 Hz max-overlap study on redrawn records: every chosen
    window is on the grid (in samples), every record is redrawn, and each draw's chosen
    cell, refit directly by :class:`ReconstructionPath` on the same records, scores as the
    runner's."""
    from torchrr.nn import SBTR

    module = example("window_offsets")
    found = module.selection_draws(cases=("First",), draws=3)["First"]
    assert found["scores"].shape == found["search"].shape == (3, 4)
    assert torch.equal(found["search"][:, 2:], found["scores"][:, 2:])
    grid = {round(50.0 * t) for t in torch.linspace(0.1, 6.0, 8, dtype=torch.float64).tolist()}
    assert set(found["cell"][:, 0].tolist()) <= grid
    assert torch.allclose(found["window"], found["cell"][:, 0].double() / 50.0)
    shipped = torch.tensor([12.18, 10.59, 28.90, 22.09], dtype=torch.float64)
    assert (found["scores"] - shipped).abs().amin(1).gt(0.01).all()
    for k in range(3):
        size, value = (int(v) for v in found["cell"][k])
        cell = module.Cell(module.MAX_OVERLAP, "First", 50.0, 6.0, size, SBTR(), value)
        redraw = functools.partial(module._redraw, seed=200 + 3 * k)
        fitted = module.fit_cell(cell, redraw)
        direct = module._scores(fitted, fitted.model, "val") + module._scores(fitted, fitted.model)
        assert torch.allclose(found["scores"][k], torch.tensor(direct, dtype=torch.float64))
        # The search's validation: the same cell fitted on the training record alone.
        alone = module.fit_cell(cell._replace(refit=False), redraw)
        searched = torch.tensor(module._scores(alone, alone.model, "val"), dtype=torch.float64)
        assert torch.allclose(found["search"][k, :2], searched)
    out = capsys.readouterr().out
    assert "First, chosen T_w over 3 draws:" in out
    assert "the shipped draw chooses 3.48 s (val 12.18 / 10.59, in the search " in out
    assert "First, val as searched, 3 draws" in out
    for k in range(3):
        size, value = (int(v) for v in found["cell"][k])
        assert f"  seeds {200 + 3 * k} on: T_w {size / 50.0:.2f} s ({size} samples), " in out
        assert f"latent {value}; val {module.percents(found['scores'][k, :2].tolist())} (in" in out


def test_selection_draws_full_runs_the_full_section_on_the_pool(at_root, monkeypatch):
    """``full=True`` searches the config's ``full:`` cases (Table 5.14's 25 windows at
    1 kHz), on a process pool when ``workers`` is given, and refuses a rate beside it."""
    from concurrent.futures import ProcessPoolExecutor

    module = example("window_offsets")
    seen = []

    class Stop(Exception):
        pass

    def first_run(run, signal_seed_offset, executor):
        seen.append((run, signal_seed_offset, executor))
        raise Stop

    monkeypatch.setattr(module, "run_case", first_run)
    with pytest.raises(Stop):
        module.selection_draws(module.ADA_STRIDE, ("linear s=32",), draws=2, full=True, workers=1)
    ((run, offset, pool),) = seen
    full = load_config(module.ADA_STRIDE, full=True)["runs"]["linear s=32"]
    assert run == full and offset == 0 and isinstance(pool, ProcessPoolExecutor)
    assert run["rig"]["fs"] == 1000.0 and run["grid"]["strides"] == [32]
    assert run["grid"]["window_lengths"] == {"start": 0.1, "stop": 6.0, "num": 25}
    with pytest.raises(ValueError, match="not both"):
        module.selection_draws(module.ADA_STRIDE, ("linear s=32",), full=True, rate=250.0)


def test_fit_cell_signal_seed_offset_is_the_runners_redraw(at_root):
    """``fit_cell``'s ``signal_seed_offset`` redraws all three records as ``run_case``'s
    does, the same records as the config edit that sets each seed (``_redraw``)."""
    from torchrr.nn import SBTR

    module = example("window_offsets")
    cell = module.Cell(module.MAX_OVERLAP, "First", 50.0, 6.0, 60, SBTR(), 60)
    offset = module.fit_cell(cell, signal_seed_offset=203)
    edited = module.fit_cell(cell, functools.partial(module._redraw, seed=203))
    shipped = module.fit_cell(cell)
    for name in ("train", "val", "test"):
        for key in ("u", "z"):
            assert torch.equal(offset.sets[name][key], edited.sets[name][key])
        assert not torch.equal(offset.sets[name]["u"], shipped.sets[name]["u"])


def test_dissertation_cells_recordings_redraw_every_record_by_the_seed_offset(at_root):
    """``recordings``' ``signal_seed_offset`` gives the records of the config with every
    signal seed shifted by it (``fir_draws``' redraws), and 0 the shipped records."""
    from torchrr.experiments.runner import build_systems, simulate_sets

    module = example("dissertation_cells")
    config, case = "configs/fir_comparison.yaml", "nonlinear FIR-DT"
    _, _, shipped, _ = module.recordings(config, case, 2.0)
    run, systems, redrawn, _ = module.recordings(config, case, 2.0, signal_seed_offset=203)
    shifted = copy.deepcopy(run)
    for name in ("train", "val", "test"):
        shifted["signals"][name]["seed"] += 203
    edited = simulate_sets(shifted, build_systems(shifted), 2.0 + 2.0 / run["rig"]["fs"], 0, 0)
    for name in ("train", "val", "test"):
        assert torch.equal(redrawn[name]["u"], edited[name]["u"])
        assert torch.equal(redrawn[name]["z"], edited[name]["z"])
        assert not torch.equal(redrawn[name]["u"], shipped[name]["u"])


def test_print_split_draws_summarises_the_corrected_redraws(capsys):
    """The redraws' split against Table 5.15's linear 32 ms row (val 2.13 / 0.84, test
    1.96 / 1.42): the refit's largest difference from the runner's, the medians (torch's:
    the lower middle value) and the draws whose model validates within 1.25 times it."""
    module = example("window_offsets")
    model = torch.tensor(
        [[2.0, 0.9, 4.0, 3.0], [5.0, 2.0, 8.0, 6.0], [1.0, 0.5, 2.0, 2.0]], dtype=torch.float64
    )
    final = model.clone()
    final[1, 3] += 0.01
    corrected = torch.tensor(
        [[1.0, 0.4, 1.96, 1.42], [2.0, 1.0, 3.92, 2.84], [0.5, 0.2, 0.98, 0.71]],
        dtype=torch.float64,
    )
    module._print_split_draws("linear s=32", final, model, corrected)
    assert capsys.readouterr().out.splitlines() == [
        "linear s=32, 3 redraws split: refit against the runner's final model, largest "
        "difference 0.01 points",
        "  model: median val 2.00 / 0.90, test 4.00 / 3.00 (2.04 / 2.11 times Table 5.15's "
        "test), test 2.00 / 2.00 to 8.00 / 6.00",
        "  offset and ramp corrected: median val 1.00 / 0.40, test 1.96 / 1.42 (1.00 / 1.00 "
        "times Table 5.15's test), test 0.98 / 0.71 to 3.92 / 2.84",
        "  2 draws with val within 1.25 times Table 5.15's: corrected test median 0.98 / 0.71 "
        "(0.50 / 0.50 times)",
    ]


def test_print_draws_places_the_table_gap_among_the_draws(capsys):
    """The table's road-to-validation gap placed among the draws': four draws whose road
    error is 1-4 times their validation error; a gap of 2.5 lies above two of them (torch's
    median is the lower middle value)."""
    module = example("window_offsets")
    scores = torch.tensor([[1.0, 1.0], [2.0, 4.0], [4.0, 12.0], [8.0, 32.0]], dtype=torch.float64)
    reference = torch.tensor([2.0, 5.0], dtype=torch.float64)
    module.print_draws("Case", "spring_defl", scores, "Table X", reference, 1.25)
    gap = next(line for line in capsys.readouterr().out.splitlines() if "test / val" in line)
    assert gap == (
        "  test / val, median of the draws: 2.00; Table X: 2.50, at percentile 50 of ours"
    )


@pytest.mark.parametrize("penalty", ["triangular", "difference-triangular"])
def test_squared_fir_penalty_path_solves_the_squared_tikhonov_problem(penalty):
    """fir_penalty_power's path: ``(X'X + alpha^2 M^2) beta = X'Y`` with M of eqs. 7.12-7.14,
    against a dense solve, and its structured ``M^-1`` against ``torch.linalg.solve``."""
    from torchrr.nn.regressors.fir import fir_penalty

    module = example("fir_penalty_power")
    gen = torch.Generator().manual_seed(0)
    X = torch.randn(300, 2, 13, dtype=torch.float64, generator=gen)
    Y = torch.randn(300, 1, dtype=torch.float64, generator=gen)
    M = fir_penalty(penalty, 13, 2)
    x = torch.randn(26, 3, dtype=torch.float64, generator=gen)
    inverse = module.penalty_inverse_times(penalty, 2, x)
    assert torch.allclose(inverse, torch.linalg.solve(M, x), rtol=0, atol=1e-12)
    path = module.SquaredPenaltyFIRPath(penalty, "structured").fit(X, Y)
    flat = X.reshape(300, -1)
    for alpha in (1e-3, 0.7, 5.0):
        expected = torch.linalg.solve(flat.T @ flat + alpha**2 * M @ M, flat.T @ Y)
        assert torch.allclose(path.regressor(alpha).coef_, expected, rtol=0, atol=1e-11)


def test_offset_ramp_projector_keeps_only_offset_or_ramp():
    module = example("window_offsets")
    offset = module.offset_ramp_projector(5, torch.float64, degree=0)
    window = torch.tensor([1.0, 2.0, 3.0, 4.0, 6.0], dtype=torch.float64)
    assert torch.allclose(window @ offset, torch.full((5,), 3.2, dtype=torch.float64))
    both = module.offset_ramp_projector(5, torch.float64)
    ramp = torch.arange(5, dtype=torch.float64) * 0.5 - 1.0
    assert torch.allclose(ramp @ both, ramp)
    with pytest.raises(ValueError, match="degree"):
        module.offset_ramp_projector(5, torch.float64, degree=2)


@pytest.mark.filterwarnings("ignore")
def test_record_ends_carry_the_middle_merge_training_column(at_root):
    """The 50 Hz max-overlap Middle cell on its unpadded training record: the zero-filled
    ends give its training column; filled from the edge windows or with the true drive, it
    falls by an order of magnitude (docs/results.md, the training columns)."""
    module = example("record_ends")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    found = module.training_scores(middle)
    merged, edges, true_ends, inside = (found[d] for d in module.DRIVES)
    for k in range(2):
        assert merged[k] > 10.0
        assert max(edges[k], true_ends[k], inside[k]) < 0.25 * merged[k]
        assert true_ends[k] < edges[k]  # the edge windows' guesses are not the truth


@pytest.mark.filterwarnings("ignore")
def test_causal_lookahead_carries_the_minimum_phase_last_merge(at_root):
    """The 50 Hz sprung-displacement Last cell: even fitted on the road itself, a window that
    ends at the predicted sample misses by percents; two samples after it, the error falls by
    more than an order of magnitude (docs/results.md, non-minimum phase)."""
    module = example("causal_lookahead")
    cell = next(c for c in module.LAST_CELLS if c.case == "Sprung disp.: Last")
    found = module.lookahead_scores(cell, lags=(0, 2))
    for name in module.SETS:
        for label in ("model", "fit on the set"):
            last, ahead = found[name, 0, label][0], found[name, 2, label][0]
            assert last > 2.0 and ahead < 0.05 * last


@pytest.mark.filterwarnings("ignore")
def test_causal_lookahead_first_merge_lacks_the_past(at_root):
    """The 50 Hz sprung-displacement First cell: a window that starts at the predicted
    sample misses by percents, one second of past brings it more than ten times lower
    (docs/results.md, non-minimum phase); an unknown merge is refused."""
    module = example("causal_lookahead")
    cell = next(c for c in module.FIRST_CELLS if c.case == "Sprung disp.: First")
    found = module.lookahead_scores(cell, lags=(0, 50), merge="first")
    for name in module.SETS:
        for label in ("model", "fit on the set"):
            first, behind = found[name, 0, label][0], found[name, 50, label][0]
            assert first > 5.0 and behind < 0.1 * first
    with pytest.raises(ValueError, match="merge"):
        module.lookahead_scores(cell, lags=(0,), merge="middle")


def test_column_drive_places_each_window_column():
    module = example("causal_lookahead")
    windows = torch.arange(4 * 3, dtype=torch.float64).reshape(1, 4, 3)
    drive = module.column_drive(windows, 2, length=6)
    assert drive[0, 0].tolist() == [0.0, 0.0, 2.0, 5.0, 8.0, 11.0]


def test_priors_ratios_round_up_as_the_dissertation_tables_do():
    """Table 6.2 prints 67.39 / 62.50 = 1.08 as r_f = 2 and 67.39 / 4.65 = 14.5 as 15."""
    tables = example("priors_tables")
    assert tables._ratio(67.39, 62.50) == "2"
    assert tables._ratio(67.39, 4.65) == "15"
    assert tables._ratio(3.0, 9.2, allow_inverse=True) == "4*"
    assert tables._ratio(None, 1.0) == "-"
    blocks = example("_blocks")
    assert blocks.first_reach([1.0, 2.0, 3.0], [3.0, 2.0, 0.0]) == pytest.approx(2.5)
    assert blocks.first_reach([3.0, 1.0, 2.0], [0.5, 3.0, 2.0]) == pytest.approx(2 + 2 / 3)
    assert blocks.first_reach([1.0, 2.0], [3.0, 2.0]) is None


@pytest.mark.filterwarnings("ignore")
def test_chapter6_crossings_unpadded_validation_delays_the_low_damping_crossing(at_root):
    """Table 6.4's linear b_A = 125 at 50 Hz, on the two windows around its crossing: with the
    validation record padded as shipped the curve crosses 1 % between them (5.09 s), windowed
    as recorded it stays above 1.4 % on both (docs/results.md, section 6.2)."""
    module = example("chapter6_crossings")
    cases = [module.dead_case(125.0, "auto"), module.dead_case(125.0, 0.0)]
    raw = module.linear_config(cases)
    grid = np.linspace(0.1, 15.0, 30)
    raw["grid"]["window_lengths"] = [float(grid[9]), float(grid[10])]
    found = module.crossings(raw)
    padded_t, padded = found["b_A=125 d=auto"]
    bare_t, bare = found["b_A=125 d=0.0"]
    assert padded_t == pytest.approx(5.09, abs=0.01)
    assert bare_t is None and min(bare.values()) > 1.4
    assert all(bare[w] > padded[w] for w in padded)


def test_chapter6_crossings_phi_band_is_crossed_up_to_the_lag_range_searched():
    """Table 6.4's t_phi(u, z): long after the car has settled, |phi(u, z)| of the APRBS
    record keeps leaving the white-noise band, so the last lag outside it is the end of
    the range searched, whatever that range (docs/results.md, section 6.1)."""
    module = example("chapter6_crossings")
    params = module.QuarterCarParams(damping=500.0).linear()
    searched = (8.0, 10.0, 12.0)
    for share, lasts in module.band_crossings(params, 1000.0, searched):
        assert share > 20.0  # a null correlation leaves 5 % outside
        assert all(end - 0.5 < last <= end for last, end in zip(lasts, searched))


def test_chapter6_crossings_dead_nonlinear_cases_redraw_only_training_and_validation(
    at_root, tmp_path
):
    """The unpadded nonlinear cases, as the runner reads them: each draw seeds training and
    validation as ``draw_signals`` does, the road stays the shipped one and padded, and the
    validation record is windowed as recorded."""
    module = example("chapter6_crossings")
    raw = yaml.safe_load(module.CONFIG.read_text())
    raw["full"]["cases"] = module.dead_nonlinear_cases({500.0: (None, 4)})
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    runs = load_config(path, full=True)["runs"]
    assert list(runs) == ["b_A=500 d=0.0", "b_A=500 d=0.0 draw=4"]
    seeds = [{k: runs[n]["signals"][k]["seed"] for k in ("train", "val", "test")} for n in runs]
    assert seeds == [{"train": 0, "val": 1, "test": 2}, {"train": 108, "val": 109, "test": 2}]
    for run in runs.values():
        assert run["signals"]["padded"] == ["test"]
        assert run["rig"]["fs"] == 400.0 and not run["rig"]["linear"]
        assert run["grid"]["window_lengths"][0] == pytest.approx(1.663158)


def test_chapter6_crossings_three_second_step_record_gives_table_6_4():
    """Table 6.4's linear b_A = 125 sprung settling times (2.86 / 2.96 s) come from a 3 s
    step record; our 10 s record sees the mass leave the band again (docs/results.md)."""
    module = example("chapter6_crossings")
    params = module.QuarterCarParams(damping=125.0).linear()
    short = module.settling_times(params, 3.0)
    long = module.settling_times(params, 10.0)
    assert short == pytest.approx([0.58, 2.86, 0.88, 2.96], abs=0.015)
    assert long[1] > 3.3 and long[3] > 5.0
    # Where the record ends settled, the reading is the library's.
    settled = step_response_times(params, fs=1000.0, duration=10.0)["sprung"]
    assert long[1] == pytest.approx(settled.settling_95)
    assert long[3] == pytest.approx(settled.settling_99)


@pytest.mark.parametrize("decomposition", ["svd", "structured"])
def test_fir_penalty_layout_stacks_the_penalty_over_every_column(decomposition):
    """The ``stacked`` layout solves eq. 3.21 with eq. 7.12's W (and 7.13's A) built for all
    o*s columns as one lag axis; the shipped layout builds it per channel; for FIR-RR both
    are Gamma = alpha I."""
    from torchrr.nn import FIRDifferenceTriangular, FIRRidge, FIRTriangular
    from torchrr.nn.regressors.fir import fir_penalty

    module = example("fir_penalty_layout")
    gen = torch.Generator().manual_seed(0)
    n, o, s, alpha = 80, 2, 9, 0.7
    X = torch.randn(n, o, s, generator=gen, dtype=torch.float64)
    Y = torch.randn(n, 1, generator=gen, dtype=torch.float64)
    flat = X.reshape(n, -1).numpy()

    def solve(m):
        return np.linalg.solve(flat.T @ flat + alpha**2 * m.numpy(), flat.T @ Y.numpy())

    for base, penalty in (
        (FIRTriangular, "triangular"),
        (FIRDifferenceTriangular, "difference-triangular"),
    ):
        stacked = module.stacked(base)(alpha, decomposition=decomposition).fit(X, Y)
        shipped = base(alpha, decomposition=decomposition).fit(X, Y)
        expected = solve(fir_penalty(penalty, o * s, channels=1))
        np.testing.assert_allclose(stacked.coef_.numpy(), expected, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(
            shipped.coef_.numpy(), solve(fir_penalty(penalty, s, channels=o)), rtol=1e-8
        )
        assert not np.allclose(stacked.coef_.numpy(), shipped.coef_.numpy(), rtol=1e-3)
    ridge = module.stacked(FIRRidge)(alpha, decomposition=decomposition).fit(X, Y)
    np.testing.assert_allclose(ridge.coef_.numpy(), solve(torch.eye(o * s)), rtol=1e-8)


@pytest.mark.filterwarnings("ignore")
def test_draws_1khz_merges_share_one_fit_as_separate_fits_would_give(at_root, monkeypatch):
    """The block merges that share one fit per draw (``fit_like``) score exactly as each
    merge's cell refit on its own: run at 50 Hz, where both are the same cells."""
    module = example("window_offsets")
    middle = next(c for c in module.MAX_OVERLAP_CELLS if c.case == "Middle")
    monkeypatch.setattr(module, "MIDDLE_1KHZ_AT_RATE", middle)
    monkeypatch.setattr(module, "LATENT_6S_1KHZ", dict.fromkeys(module.LATENT_6S_1KHZ, 300))
    found = module.draws_1khz_merges(draws=2)
    for case in module.LATENT_6S_1KHZ:
        shared, separate = found[f"{case} at 50 Hz (300 samples)"], found[f"{case} (300 samples)"]
        assert shared.shape == (2, 4)
        torch.testing.assert_close(shared, separate, rtol=1e-8, atol=1e-8)
    # The merges differ from one another: a shared fit did not give one merge four times.
    assert not torch.allclose(found["First (300 samples)"], found["Middle (300 samples)"])


def test_validation_readings_divide_both_validations_by_the_dissertations(at_root):
    """The two readings of a table's validation column: the final model's and the search's
    validation of the runner's own run, each over the dissertation's value."""
    module = example("validation_readings")
    from torchrr.experiments.runner import run_case

    config = "configs/merge_methods.yaml"
    found = module.ratios(config, ("Middle",))["Middle"]
    out = run_case(load_config(config)["runs"]["Middle"])
    theirs = module.VALIDATION[config]["Middle"]
    final = [out["mffe"]["val"][s] / v for s, v in theirs.items()]
    search = [out["best"]["val_mffe"][s] / v for s, v in theirs.items()]
    torch.testing.assert_close(found, torch.tensor([final, search], dtype=torch.float64))
    # The search scores a fit on training alone, the final model is fitted on validation too.
    assert (found[1] > found[0]).all()
    lo, hi, gm, within = module.summary({"Middle": found})[module.READINGS[0]]
    assert lo == pytest.approx(min(final)) and hi == pytest.approx(max(final))
    assert gm == pytest.approx(math.sqrt(final[0] * final[1]))
    assert within == sum(1 / 1.5 <= r <= 1.5 for r in final)
    with pytest.raises(ValueError, match="no dissertation validation"):
        module.ratios(config, ("Nonexistent",))


@pytest.mark.filterwarnings("ignore")
def test_reading_draws_score_one_road_and_two_validations(at_root):
    """Each redraw fits its cell twice: the final model (refit on training + validation, as
    joint_draws refits it) and the search's fit on training alone. Both rows carry the
    final model's road error; their validations differ."""
    module = example("window_offsets")
    cell = module.ADA_NONMINIMUM_1KHZ_CELLS[1]._replace(
        rate=50.0, size=300, value=300, regressor=module.SBTR()
    )
    rows = module.reading_draws((cell,), draws=2)[cell.case]
    assert rows["final"].shape == rows["search"].shape == (2, 2)
    torch.testing.assert_close(rows["final"][:, 1:], rows["search"][:, 1:])
    assert not torch.allclose(rows["final"][:, :1], rows["search"][:, :1])
    joint = module.joint_draws((cell,), draws=2)[f"{cell.case} ({cell.size} samples)"]
    torch.testing.assert_close(rows["final"], joint)


def test_nonlinear_stride_full_cells_are_cells_of_the_full_study(at_root):
    """The cells of ``window_offsets.nonlinear_stride_full`` (and of ``road_amplitude``'s
    ``stride_1khz``) and of ``nonlinear_stride_4ms_full`` are windows, strides and latent
    counts that ``ada_stride_nonlinear --full`` can choose: a window of its grid at its rate,
    its case's stride, L <= L_max."""
    from torchrr.experiments.config import window_lengths
    from torchrr.experiments.runner import window_samples

    module = example("window_offsets")
    config = load_config("configs/ada_stride_nonlinear.yaml", full=True)
    cells = (*module.NONLINEAR_STRIDE_FULL_CELLS, module.NONLINEAR_STRIDE_4MS_FULL_CELL)
    assert [cell.stride for cell in cells] == [8, 16, 32, 64, 4]
    for cell in cells:
        run = config["runs"][cell.case]
        fs = float(run["rig"]["fs"])
        lengths = window_lengths(run["grid"]["window_lengths"])
        assert cell.rate is None and fs == 1000.0
        assert run["grid"]["strides"] == [cell.stride]
        assert cell.size in window_samples(lengths, fs)
        assert cell.longest == pytest.approx(max(lengths))
        record = round(float(run["signals"]["train"]["duration"]) * fs)  # unpadded
        assert run["signals"]["padded"] == ["val", "test"]
        assert 0 < cell.value <= (record - cell.size) // cell.stride + 1  # training windows


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("case", ["raw", "velocity"])
def test_noise_floor_rescales_the_runners_own_draw_and_refits_its_cell(at_root, case):
    """``noise_floor.py`` keeps the runner's noise draw and only rescales it to the scored
    samples' deviation, before the integration chain; that floor is higher on every record,
    and the refit on the runner's records repeats the runner's own row and floor (Table
    5.18's noisy raw accelerations and velocities)."""
    from torchrr.experiments.runner import run_case

    module = example("noise_floor")
    run, _, sets = module.recordings(full=False, case=case)
    for s in sets.values():
        noise, rescaled = s["z_record"] - s["z_clean"], s["z_scored"] - s["z_clean"]
        gain = rescaled.abs().sum(-1) / noise.abs().sum(-1)
        # The same draw: the chain (integration, mean removal) is linear in the noise.
        torch.testing.assert_close(rescaled, noise * gain[..., None])
        assert (gain > 1.0).all()  # the dead time lowers the whole record's deviation
        other = s["other_record"] - s["z_clean"]
        assert not torch.allclose(other, noise)  # an independent draw
        if case == "raw":  # white noise: one draw's size is another's
            assert float(other.abs().mean()) == pytest.approx(float(noise.abs().mean()), rel=0.1)
    floors = module.floors((case,))
    out = run_case(run)
    assert out["best"]["window_size"] == module.CELLS[case, False][0]
    assert out["best"]["value"] == module.CELLS[case, False][2]
    found = module.refit(case=case)
    for name in sets:
        runner = [out["mffe"][name][c] for c in out["sensors"]]
        assert found["record", name, "noisy"] == pytest.approx(runner, rel=1e-9)
        floor = [out["noise_floor"][name][c] for c in out["sensors"]]
        assert floors[case, 50.0, name, "record"] == pytest.approx(floor, rel=1e-9)
        scored, record = floors[case, 50.0, name, "scored"], floors[case, 50.0, name, "record"]
        assert all(s > r for s, r in zip(scored, record))
        if case == "raw":
            # Against an independent recording the score cannot hide the noise it reproduced.
            for scale in module.SCALES:
                noisy, other = found[scale, name, "noisy"], found[scale, name, "other"]
                assert all(o > n for o, n in zip(other, noisy))
