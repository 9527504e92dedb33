"""The agents' command lines: bad input is one line on stderr and exit status 2 (argparse's usage
error), never a traceback, an empty table of NaNs or an IndexError."""

from __future__ import annotations

import pytest

from agents import compare, evaluate, heuristics, power_report, train


def _usage_error(main, argv, capsys) -> str:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("main, argv, message", [
    (heuristics.main, ["--episodes", "0"], "--episodes: 0 is invalid: must be >= 1"),
    (heuristics.main, ["--episodes", "1", "--param", "nope=1"],
     "unknown parameter(s) ['nope'] of policy 'slip'"),
    (heuristics.main, ["--env", "wtim_gym/NoSuchEnv-v0", "--episodes", "1"], "NoSuchEnv"),
    (heuristics.main, ["--episodes", "1", "--set", "tip_angle=-3"],
     "tip_angle = -3 deg is invalid: must be a real number in (0, 180]"),
    (heuristics.main, ["--episodes", "1", "--rover", "no_such_rover"],
     "no rover named 'no_such_rover'; available: husky"),
    (evaluate.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "heuristic:slip",
                     "--episodes", "0", "--out", "unused"], "--episodes: 0 is invalid"),
    (evaluate.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "nope", "--episodes", "1",
                     "--out", "OUT"], "unknown policy spec 'nope'"),
    (evaluate.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "missing/model.zip",
                     "--episodes", "1", "--out", "OUT"], "no trained model at missing/model.zip"),
    (evaluate.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "random",
                     "--env-kwargs", "{bad json", "--out", "OUT"], "Expecting property name"),
    (power_report.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "heuristic:slip",
                         "--episodes", "-2", "--out", "OUT"], "--episodes: -2 is invalid"),
    (power_report.main, ["--env", "wtim_gym/SinkageEscape-v0", "--policy", "heuristic:slip",
                         "--env-kwargs", '{"tip_angle": 500}', "--out", "OUT"],
     "tip_angle = 500 deg is invalid"),
    (train.main, ["--env", "wtim_gym/SinkageEscape-v0", "--config", "no_such.yaml",
                  "--out", "OUT"], "no_such.yaml"),
    (train.main, ["--env", "wtim_gym/SinkageEscape-v0", "--config", "x.yaml",
                  "--total-timesteps", "-5", "--out", "OUT"], "--total-timesteps: -5 is invalid"),
    (compare.main, ["no_such_results.json", "--group", "a", "--vs", "b"],
     "no_such_results.json"),
])
def test_bad_input_is_a_one_line_usage_error(main, argv, message, capsys, tmp_path,
                                             monkeypatch):
    monkeypatch.chdir(tmp_path)  # the output folders land here
    monkeypatch.delenv("WTIM_GYM_TRACEBACK", raising=False)
    err = _usage_error(main, argv, capsys)
    assert message in err, err


def test_wtim_gym_traceback_shows_the_exception(monkeypatch):
    monkeypatch.setenv("WTIM_GYM_TRACEBACK", "1")
    with pytest.raises(ValueError, match="tip_angle"):
        heuristics.main(["--episodes", "1", "--set", "tip_angle=-3"])


def test_json_outputs_are_strict_json(capsys):
    """--json writes no NaN or Infinity (invalid JSON for jq and most parsers): non-finite
    summary values, such as J/m over successes when none succeeded, are null."""
    import json

    assert heuristics.main(["--policy", "naive", "--episodes", "1", "--json"]) == 0
    out = capsys.readouterr().out

    def refuse(constant):
        raise ValueError(f"non-strict JSON constant {constant}")

    summary = json.loads(out, parse_constant=refuse)["summary"]
    assert summary["success_rate"] == 0.0
    assert summary["energy_per_metre"] is None and summary["time_to_goal"] is None
