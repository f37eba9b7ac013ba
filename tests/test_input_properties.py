"""Property-based tests of what users type: every input runs or gets one clear line.

The command line and campaign files are fed random mixtures of valid and invalid
values; each either passes validation (the run itself is replaced by a sentinel
after the environment is built, so that thousands of cases stay quick) or ends
with exit status 2 and one line on stderr, never a traceback.
"""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcee_abs.cli import main
from dcee_abs.errors import InputError


class Ran(Exception):
    """The input passed every check and the run would start."""


@pytest.fixture
def no_runs(monkeypatch):
    import dcee_abs.simulation as sim
    from dcee_abs.env import BrakingEnv

    def fake(controller, road="dry", v0=20.0, **kw):
        BrakingEnv(road, v0, **{k: kw[k] for k in ("t_max",) if kw.get(k) is not None})
        raise Ran()
    monkeypatch.setattr(sim, "simulate", fake)


numbers = st.one_of(st.sampled_from(["0", "-1", "1e6", "nan", "inf", "3", "0.3", "20", "x", "",
                                     "1e-9", "2.7", "-0.0"]),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr))
roads = st.one_of(st.sampled_from(["dry", "wet", "snow", "ice", "dry->wet@0.5s", "dry->wet",
                                   "5,1.4,0.9,-1", "5,1e-9,1,-1", "1,2", "tir:none.tir",
                                   "dry->wet@1s->snow@1m", "->", "@", ",,,"]),
                  st.text(alphabet="drywetsno0123456789.,-+>@sm: ", max_size=20))
options = st.lists(st.one_of(
    st.tuples(st.just("--speed"), numbers), st.tuples(st.just("--seed"), numbers),
    st.tuples(st.just("--surface"), roads), st.tuples(st.just("--switch-to"), roads),
    st.tuples(st.just("--switch-at"), numbers), st.tuples(st.just("--switch-at-distance"), numbers),
    st.tuples(st.just("--controller"), st.sampled_from(["oracle", "none", "csp", "pid", ""])),
    st.tuples(st.just("--particles"), numbers), st.tuples(st.just("--road-mu"), numbers),
    st.tuples(st.just("--observer"), st.sampled_from(["rpf", "kalman"])),
    st.tuples(st.just("--format"), st.sampled_from(["csv", "parquet", "xml"]))), max_size=5)


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(options)
def test_run_options_run_or_say_why_in_one_line(no_runs, capsys, opts):
    argv = ["run"] + [x for pair in opts for x in pair]
    try:
        code = main(argv)
    except Ran:
        return
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("dcee-abs: error:"), (argv, err)


values = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-10, 10 ** 7),
                                st.floats(allow_nan=True), st.sampled_from(
                                    ["dry", "oracle", "dcee", "wet->snow@1s", "world", "ice"])),
                      lambda inner: st.one_of(st.lists(inner, max_size=3),
                                              st.dictionaries(st.sampled_from(
                                                  ["sample", "seed", "from", "particles",
                                                   "trigger", "x"]), inner, max_size=3)),
                      max_leaves=6)


def _toml(value):
    """A TOML literal of a JSON-like value (None stands for a key left out)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if value != value else ("inf" if value == float("inf") else
                                             "-inf" if value == float("-inf") else repr(value))
    if isinstance(value, (int, str)):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value if v is not None) + "]"
    return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items() if v is not None) + "}"


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["controllers", "surfaces", "speeds", "seeds", "t_max",
                                        "timeseries", "colour"]), values, max_size=7))
def test_campaign_files_load_or_say_why(tmp_path_factory, data):
    from dcee_abs.experiments.sweep import load_campaign
    text = "\n".join(f"{k} = {_toml(v)}" for k, v in data.items() if v is not None) + "\n"
    path = tmp_path_factory.mktemp("c") / "c.toml"
    path.write_text(text)
    try:
        campaign = load_campaign(path)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc).strip()
    else:
        assert campaign.cells
