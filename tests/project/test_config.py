"""Project config: discovery upward from each file, --config, --isolated, pyproject,
precedence of the command line, every bad config; ``usd-xform config``."""

from __future__ import annotations

import json

import pytest

from usd_xform.cli import main

from .conftest import findings, usd_xform
from .stages import write_stage

NEG, ZERO = (-1.0, 1.0, 1.0), (0.0, 1.0, 1.0)


@pytest.fixture
def repo(tmp_path):
    """repo/a.usda (XF003 at /A, XF004 at /Z), repo/props/p.usda (XF003), repo/props/deep/d.usda (XF003)."""
    write_stage(tmp_path / "repo" / "a.usda", {"/A": NEG, "/Z": ZERO})
    write_stage(tmp_path / "repo" / "props" / "p.usda", {"/P": NEG})
    write_stage(tmp_path / "repo" / "props" / "deep" / "d.usda", {"/D": NEG})
    return tmp_path / "repo"


def check(repo, *args, cwd=None):
    return usd_xform("check", *args, "--format", "json", cwd=cwd or repo)


def test_no_config_is_todays_behaviour(repo):
    proc = check(repo, ".")
    assert proc.returncode == 1, proc.stderr
    assert sorted(findings(proc)) == [("/A", "XF003"), ("/D", "XF003"), ("/P", "XF003"), ("/Z", "XF004")]


def test_nested_configs_each_govern_their_files(repo):
    (repo / "usd-xform.toml").write_text('ignore = ["XF004"]\n')
    (repo / "props" / ".usd-xform.toml").write_text('ignore = ["negative-determinant"]\n')
    proc = check(repo, ".")
    assert proc.returncode == 0, proc.stderr
    # props/ and below: the nearest config only (no merging with the parent's)
    assert findings(proc) == [("/A", "XF003")]


def test_per_path_ignores_relative_to_the_config(repo):
    (repo / "usd-xform.toml").write_text('[per-path-ignores]\n"props/deep/**" = ["XF003"]\n"a.usda" = ["singular"]\n')
    proc = check(repo, ".")
    assert sorted(findings(proc)) == [("/A", "XF003"), ("/P", "XF003")]
    # the same from another working directory: globs are relative to the config, not to the cwd
    proc = check(repo, repo / "props", cwd=repo.parent)
    assert findings(proc) == [("/P", "XF003")]
    # a glob without a slash matches a file name at any depth
    (repo / "usd-xform.toml").write_text('[per-path-ignores]\n"d.usda" = ["XF003"]\n')
    assert ("/D", "XF003") not in findings(check(repo, "."))


def test_pyproject_table_and_precedence_in_one_directory(repo):
    (repo / "pyproject.toml").write_text('[project]\nname = "assets"\n\n[tool.usd-xform]\nignore = ["XF003"]\n')
    assert findings(check(repo, ".")) == [("/Z", "XF004")]
    # a pyproject.toml without the table is passed over: the parent's config governs
    (repo / "props" / "pyproject.toml").write_text('[project]\nname = "props"\n')
    assert ("/P", "XF003") not in findings(check(repo, "."))
    # usd-xform.toml is preferred to pyproject.toml in the same directory
    (repo / "usd-xform.toml").write_text('ignore = ["XF004"]\n')
    assert sorted(findings(check(repo, "a.usda"))) == [("/A", "XF003")]


def test_config_option_and_isolated(repo, tmp_path):
    (repo / "usd-xform.toml").write_text('ignore = ["XF003", "XF004"]\n')
    other = tmp_path / "elsewhere.toml"
    other.write_text('select = ["XF004"]\n')
    assert findings(check(repo, ".")) == []
    assert findings(check(repo, ".", "--config", other)) == [("/Z", "XF004")]  # one config for every file
    assert len(findings(check(repo, ".", "--isolated"))) == 4
    assert check(repo, ".", "--isolated").returncode == 1
    both = check(repo, ".", "--isolated", "--config", other)
    assert both.returncode == 2 and "--config and --isolated do not go together" in both.stderr


def test_command_line_wins_over_the_config(repo):
    (repo / "usd-xform.toml").write_text('fail-on = "warning"\nignore = ["XF004"]\nshear-tolerance = 45\n')
    assert check(repo, "props").returncode == 1  # the config's fail-on: warnings fail
    assert check(repo, "props", "--fail-on", "error").returncode == 0  # given, even at its default value
    assert sorted(findings(check(repo, "a.usda", "--ignore", "XF003"))) == [("/Z", "XF004")]
    # the run's settings (format) from the config of the working directory
    (repo / "usd-xform.toml").write_text('format = "sarif"\n')
    proc = usd_xform("check", "a.usda", cwd=repo)
    assert json.loads(proc.stdout)["version"] == "2.1.0"


@pytest.mark.parametrize("text, message", [
    ('ignore = ["XF003"\n', "invalid TOML"),
    ('ignor = ["XF003"]\n', "unknown key 'ignor'"),
    ('ignore = ["XF999"]\n', "key 'ignore'"),
    ('ignore = 3\n', "key 'ignore': expected an array of rule codes or slugs, got an integer"),
    ('shear-tolerance = "wide"\n', "key 'shear-tolerance': expected a number, got a string"),
    ('shear-tolerance = -1\n', "key 'shear-tolerance'"),
    ('max-instance-findings = 1.5\n', "key 'max-instance-findings': expected an integer, got a number"),
    ('fail-on = "fatal"\n', "key 'fail-on': expected one of error, warning, info, never"),
    ('no-cache = "yes"\n', "key 'no-cache': expected a boolean, got a string"),
    ('jobs = 0\n', "key 'jobs' must be >= 1"),
    ('output = "x.usda"\n', "unknown key 'output'"),
    ('per-path-ignores = ["a"]\n', "key 'per-path-ignores': expected a table"),
    ('[per-path-ignores]\n"*.usda" = ["nope"]\n', "key 'per-path-ignores.\"*.usda\"'"),
    ('\xff\xfe', "invalid TOML"),
])
def test_bad_config_is_one_line_naming_file_and_key(repo, text, message, capsys, monkeypatch):
    # a nested config is read (and refused) as the run's own; the run's settings (jobs) are the cwd's config's
    config = repo / ("usd-xform.toml" if text.startswith("jobs") else "props/usd-xform.toml")
    config.write_bytes(text.encode("latin-1"))
    monkeypatch.chdir(repo)
    assert main(["check", ".", "--format", "json"]) == 2  # the CLI's own entry point, in this process (no file is read)
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert str(config) in lines[0] and message in lines[0], lines[0]


def test_bad_config_exits_2_before_any_file_is_checked(repo):
    (repo / "props" / "usd-xform.toml").write_text("ignore = [\n")
    proc = check(repo, ".")
    assert (proc.returncode, proc.stdout) == (2, "")
    assert proc.stderr.startswith(f"usd-xform check: {repo / 'props' / 'usd-xform.toml'}: invalid TOML")


def test_bad_pyproject_table(repo):
    (repo / "pyproject.toml").write_text('[tool]\nusd-xform = 3\n')
    proc = check(repo, ".")
    assert proc.returncode == 2 and "key 'tool.usd-xform': expected a table" in proc.stderr


def test_unreadable_config_option(repo, tmp_path):
    proc = check(repo, ".", "--config", tmp_path / "missing.toml")
    assert proc.returncode == 2 and "missing.toml: cannot read the config" in proc.stderr


def test_config_subcommand_names_each_source(repo):
    (repo / "usd-xform.toml").write_text('fail-on = "warning"\n')
    (repo / "props" / "usd-xform.toml").write_text('ignore = ["XF003"]\n[per-path-ignores]\n"deep/**" = ["XF004"]\n')
    proc = usd_xform("config", "props/deep/d.usda", cwd=repo)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    own = str(repo / "props" / "usd-xform.toml")
    assert lines[0] == f"# props/deep/d.usda: governed by {own}"
    assert any(line.startswith('ignore = ["XF003"]') and line.endswith(own) for line in lines)
    assert any(line.startswith('fail-on = "warning"') and line.endswith(str(repo / "usd-xform.toml")) for line in lines)
    assert any(line.startswith("shear-tolerance = 0.001") and line.endswith("# default") for line in lines)
    assert any(line.startswith('"deep/**" = ["XF004"]') and line.endswith("(applies)") for line in lines)
    isolated = usd_xform("config", "props/deep/d.usda", "--isolated", cwd=repo).stdout
    assert "no config file governs it" in isolated and str(repo) not in isolated.split("# result cache")[0]


def test_keys_are_derived_from_the_check_options():
    from usd_xform.cli.check import settings_parser
    from usd_xform.config import NOT_KEYS, setting_actions

    keys = set(setting_actions())
    longs = {o[2:] for a in settings_parser()._actions for o in a.option_strings if o.startswith("--")}
    assert keys == longs - NOT_KEYS
    assert {"select", "extend-select", "ignore", "fail-on", "shear-tolerance", "max-instance-findings"} <= keys


@pytest.mark.parametrize("glob, path, matches", [
    ("props/**", "props/a/b.usda", True),
    ("props/*", "props/a/b.usda", False),
    ("props/*", "props/b.usda", True),
    ("**/b.usda", "b.usda", True),
    ("**/b.usda", "x/y/b.usda", True),
    ("b.usda", "x/y/b.usda", True),  # no slash: a file name anywhere
    ("x/b.usda", "y/x/b.usda", False),
    ("[ab].usda", "a.usda", True),
    ("[!ab].usda", "a.usda", False),
    ("?.usd?", "c.usdz", True),
    ("*.usda", "c.usdc", False),
])
def test_per_path_ignore_globs(tmp_path, glob, path, matches):
    from usd_xform.config import Config

    config = Config(tmp_path / "usd-xform.toml", per_path_ignores=((glob, ("XF003",)),))
    assert config.matches(glob, tmp_path / path) is matches
    assert config.ignores_for(tmp_path / path) == (["XF003"] if matches else [])
    assert config.ignores_for(tmp_path.parent / "elsewhere.usda") == []  # outside the config's directory
