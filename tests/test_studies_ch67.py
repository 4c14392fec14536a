"""The chapter-6 and chapter-7 study configs load, and one runs in quick mode."""

from pathlib import Path

import pytest

from torchrr.experiments import load_config, run_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
NAMES = (
    "regressors_nonlinearity",
    "noise",
    "mismatch",
    "fir_comparison",
    "illustrative_case",
    "sampling_frequency",
    "window_length",
    "ada_stride_nonlinear",
)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("quick", [False, True])
def test_config_loads(name, quick):
    config = load_config(CONFIGS / f"{name}.yaml", quick=quick)
    assert config["name"] == name
    assert config["reduced"].strip(), "each study says what was reduced"
    assert config["runs"]


def test_mismatch_case_runs_quick(tmp_path):
    config = load_config(CONFIGS / "mismatch.yaml", quick=True)
    case = "linear m=5 Real. SBTR"
    doc = run_study(config, out=tmp_path, cases=[case])
    assert (tmp_path / "results.md").is_file()
    scores = doc["cases"][case]["mffe"]["test"]
    assert set(scores) >= {"sprung_acc", "spring_defl"}
