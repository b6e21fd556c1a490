"""``rx150_env.yaml_io``: the one YAML reader, and every loader of the project that uses it.

Each hostile input is tried on every place that reads YAML (a mission file, a training config, a
run directory's ``config.yaml``): an alias bomb, a recursive alias, a ``!!python/object`` tag
(whose payload would create a marker file if it ran), an oversized file, and bytes that are not
UTF-8. Plus the YAML 1.2 floats (``3e-4``) and a property: every finite float's ``repr`` reads
back as that float.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rx150_env.errors import LoadError
from rx150_env.missions.mission import load_mission
from rx150_env.rl.training import load_config
from rx150_env.yaml_io import MAX_EXPANDED_NODES, MAX_YAML_BYTES, load_yaml, parse_yaml

#: 9 levels of 9 aliases each: 9 ** 9 (387 million) strings from under 1 KB of text.
ALIAS_BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    ]
)


def _load_run_config(path: Path):
    """Load ``path`` as the ``config.yaml`` of a run directory."""
    from rx150_env.rl.training import read_run_config

    return read_run_config(path.parent)


#: name -> (file name, loader): every place the project reads YAML from a user's file.
LOADERS = {
    "load_yaml": ("any.yaml", load_yaml),
    "mission": ("mission.yaml", load_mission),
    "training-config": ("config.yaml", load_config),
    "run-config": ("config.yaml", _load_run_config),
}
LOADER_PARAMS = [pytest.param(*v, id=k) for k, v in LOADERS.items()]


def _write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def test_the_alias_bomb_is_small():
    assert len(ALIAS_BOMB) < 1024


@pytest.mark.parametrize("name, loader", LOADER_PARAMS)
def test_alias_bomb_is_refused_at_once_naming_the_limit(tmp_path, name, loader):
    path = _write(tmp_path, name, ALIAS_BOMB)
    start = time.perf_counter()
    with pytest.raises(LoadError, match="MAX_EXPANDED_NODES") as exc:
        loader(path)
    assert time.perf_counter() - start < 1.0
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("name, loader", LOADER_PARAMS)
def test_recursive_alias_is_refused(tmp_path, name, loader):
    path = _write(tmp_path, name, "a: &x [1, *x]\n")
    with pytest.raises(LoadError, match="refers to itself"):
        loader(path)


@pytest.mark.parametrize(
    "tag", ["!!python/object/apply:os.system", "!!python/object/new:os.system"]
)
@pytest.mark.parametrize("name, loader", LOADER_PARAMS)
def test_python_tags_are_refused_and_nothing_runs(tmp_path, name, loader, tag):
    marker = tmp_path / "pwned"
    path = _write(tmp_path, name, f'name: x\nenv_id: {tag} ["touch {marker}"]\n')
    with pytest.raises(LoadError, match="tag not allowed"):
        loader(path)
    assert not marker.exists()


@pytest.mark.parametrize("name, loader", LOADER_PARAMS)
def test_oversized_file_is_refused_before_it_is_read(tmp_path, name, loader):
    path = _write(tmp_path, name, "# " + "x" * (MAX_YAML_BYTES + 10) + "\n")
    with pytest.raises(LoadError, match=r"bytes.*limit") as exc:
        loader(path)
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("name, loader", LOADER_PARAMS)
def test_non_utf8_and_directories_are_clean_errors(tmp_path, name, loader):
    with pytest.raises(LoadError, match="UTF-8"):
        loader(_write(tmp_path, name, b"name: \xff\xfe\n"))
    folder = tmp_path / "sub" / name
    folder.mkdir(parents=True)
    with pytest.raises(LoadError, match="not a file"):
        loader(folder)


def test_the_limit_is_on_the_expansion_not_on_plain_size():
    # A wide document without aliases but under the node limit loads; one alias too many fails.
    parse_yaml("[" + ", ".join(["1"] * 1000) + "]")
    n = int(math.isqrt(MAX_EXPANDED_NODES)) + 2
    wide = f"a: &a [{', '.join(['1'] * n)}]\nb: [{', '.join(['*a'] * n)}]\n"
    with pytest.raises(LoadError, match="MAX_EXPANDED_NODES"):
        parse_yaml(wide)
    # Aliases that expand to little are fine (a config may share a block).
    assert parse_yaml("a: &a {x: 1}\nb: *a\n") == {"a": {"x": 1}, "b": {"x": 1}}


@pytest.mark.parametrize(
    "text, value",
    [
        ("3e-4", 3e-4),
        ("3E-4", 3e-4),
        ("1e6", 1e6),
        ("-2.5e+3", -2500.0),
        ("3.0e-4", 3e-4),
        (".5", 0.5),
        ("1.", 1.0),
        ("12", 12),
        ("e5", "e5"),
        ("1e", "1e"),
        ("0x1F", 31),
        (".inf", math.inf),
    ],
)
def test_yaml_1_2_floats(text, value):
    got = parse_yaml(f"v: {text}\n")["v"]
    assert got == value and type(got) is type(value)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_finite_float_reads_back_from_its_repr(x):
    got = parse_yaml(repr(x))
    assert isinstance(got, float) and got == x


def test_a_config_learning_rate_written_3e_4_is_a_float(tmp_path):
    cfg = load_config(_write(tmp_path, "c.yaml", "ppo: {learning_rate: 3e-4}\n"))
    assert cfg["ppo"]["learning_rate"] == 3e-4


def test_written_results_get_the_permissions_a_plain_open_gives(tmp_path):
    """issue 30 §7: result files were 0600 (the temporary file's) beside 0644 pictures."""
    import os

    from rx150_env.yaml_io import write_json

    plain = tmp_path / "plain.png"
    plain.write_bytes(b"x")
    written = write_json(tmp_path / "result.json", {"a": 1})
    assert os.stat(written).st_mode & 0o777 == os.stat(plain).st_mode & 0o777
