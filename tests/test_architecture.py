"""The package's import rules, as a test that fails when one is broken.

* the import-linter contracts in pyproject.toml (``[tool.importlinter]``) all hold;
* no module imports a ``_private`` name of another module, and nothing but the CLI
  itself imports :mod:`robot_drummer.cli` (``src/`` and ``bench/`` scanned);
* the pure modules really are pure at run time: importing :mod:`robot_drummer.functional`
  loads neither mjlab nor warp, importing :mod:`robot_drummer.metrics`, the option
  dataclasses (:mod:`robot_drummer.options`, :mod:`robot_drummer.scene_cfg`), :mod:`robot_drummer.errors`
  or the CLI not even torch or MuJoCo;
* whichever of the task's modules is imported first, mjlab's entry-point import of the
  task (``robot_drummer.tasks.drumming.config.g1``) succeeds and registers it: no import circle.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "robot_drummer"
TASK_ID = "RobotDrummer-G1-v0"
MAX_IGNORED_IMPORTS = 5


def _python(code: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter of this venv, from the repository root."""
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False
    )


# --- (a) import-linter contracts ---------------------------------------------------------


def _contracts() -> list[dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return config["contracts"]


def test_import_linter_contracts_hold():
    lint_imports = Path(sys.executable).with_name("lint-imports")
    assert lint_imports.exists(), f"{lint_imports} missing: install requirements.lock"
    result = subprocess.run(
        [str(lint_imports), "--no-cache", "--no-logo"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    report = result.stdout + result.stderr
    assert result.returncode == 0, report
    n = len(_contracts())
    assert f"Contracts: {n} kept, 0 broken." in report, report


def test_contracts_cover_the_rules_with_few_ignores():
    contracts = {c["id"]: c for c in _contracts()}
    assert {
        "one-way",
        "music",
        "functional",
        "sim",
        "planner",
        "tasks",
        "runs-train",
        "metrics",
        "cli",
        "errors",
        "scene-cfg",
        "options",
    } <= set(contracts)
    ignored = [imp for c in contracts.values() for imp in c.get("ignore_imports", [])]
    assert len(ignored) <= MAX_IGNORED_IMPORTS, ignored
    # The pure layers forbid the simulator stack even through indirect imports.
    for cid in ("functional", "metrics"):
        assert {"mjlab", "warp", "mujoco_warp"} <= set(contracts[cid]["forbidden_modules"])
        assert not contracts[cid].get("allow_indirect_imports", False)
    assert "torch" in contracts["metrics"]["forbidden_modules"]


# --- (b) private names and the CLI, by AST -------------------------------------------------


@dataclass(frozen=True)
class Imported:
    """One name a file imports from the package: ``module`` (resolved) and ``name`` (or None)."""

    file: Path
    line: int
    module: str
    name: str | None


def _module_name(path: Path) -> str:
    """``src/robot_drummer/a/b.py`` → ``robot_drummer.a.b``; ``bench/x.py`` → ``bench.x``."""
    rel = path.relative_to(SRC if path.is_relative_to(SRC) else ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    package = _module_name(path).split(".")
    if path.name != "__init__.py":
        package.pop()
    base = package[: len(package) - node.level + 1]
    return ".".join([*base, node.module] if node.module else base)


def _is_module(dotted: str) -> bool:
    rel = Path(*dotted.split("."))
    return (SRC / rel).with_suffix(".py").is_file() or (SRC / rel / "__init__.py").is_file()


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _package_imports(path: Path) -> list[Imported]:
    """Every import of ``robot_drummer`` in ``path``, plus ``alias._name`` uses of imported modules."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[Imported] = []
    module_aliases: dict[str, str] = {}  # local name -> robot_drummer module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "robot_drummer":
                    found.append(Imported(path, node.lineno, alias.name, None))
                    if alias.asname:
                        module_aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(path, node)
            if module.split(".")[0] != "robot_drummer":
                continue
            for alias in node.names:
                found.append(Imported(path, node.lineno, module, alias.name))
                if _is_module(f"{module}.{alias.name}"):
                    module_aliases[alias.asname or alias.name] = f"{module}.{alias.name}"
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in module_aliases
            and _is_private(node.attr)
        ):
            found.append(Imported(path, node.lineno, module_aliases[node.value.id], node.attr))
    return found


def _scanned_files() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py")) + sorted((ROOT / "bench").glob("*.py"))
    assert len(files) > 20
    return files


def _where(imp: Imported) -> str:
    return f"{imp.file.relative_to(ROOT)}:{imp.line}"


def test_no_private_name_crosses_modules():
    bad = []
    for path in _scanned_files():
        own = _module_name(path)
        for imp in _package_imports(path):
            if imp.module == own:
                continue
            private = [p for p in imp.module.split(".") if _is_private(p)]
            if imp.name is not None and _is_private(imp.name):
                private.append(imp.name)
            if private:
                bad.append(f"{_where(imp)}: {imp.module} {imp.name or ''} uses private {private}")
    assert not bad, "private names imported from another module:\n" + "\n".join(bad)


def test_nothing_imports_the_cli():
    bad = []
    for path in _scanned_files():
        if path.is_relative_to(PACKAGE / "cli"):
            continue
        for imp in _package_imports(path):
            target = imp.module if imp.name is None else f"{imp.module}.{imp.name}"
            if imp.module == "robot_drummer.cli" or target == "robot_drummer.cli":
                bad.append(f"{_where(imp)}: imports {target}")
    assert not bad, "robot_drummer.cli is imported by:\n" + "\n".join(bad)


def test_ast_scan_sees_the_violations_it_looks_for(tmp_path, monkeypatch):
    """The scan itself works: a fake module breaking both rules is caught."""
    fake_pkg = tmp_path / "src" / "robot_drummer"
    (fake_pkg / "tasks").mkdir(parents=True)
    (fake_pkg / "__init__.py").write_text("")
    (fake_pkg / "runs.py").write_text("")
    (fake_pkg / "tasks" / "__init__.py").write_text("")
    bad = fake_pkg / "tasks" / "bad.py"
    bad.write_text(
        "from robot_drummer.runs import _quiet\n"
        "from .. import runs, cli\n"
        "import robot_drummer.cli as c\n"
        "runs._make_runner()\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "src")
    imports = {(i.module, i.name) for i in _package_imports(bad)}
    assert ("robot_drummer.runs", "_quiet") in imports
    assert ("robot_drummer", "cli") in imports
    assert ("robot_drummer.cli", None) in imports
    assert ("robot_drummer.runs", "_make_runner") in imports


# --- (c) the pure modules load no simulator ------------------------------------------------


@pytest.mark.parametrize(
    ("modules", "absent"),
    [
        (
            ["robot_drummer.functional.mdp", "robot_drummer.functional.hits"],
            ["mjlab", "warp", "mujoco_warp", "mujoco"],
        ),
        (["robot_drummer.metrics"], ["torch", "mjlab", "warp", "mujoco_warp", "mujoco"]),
        (
            [
                "robot_drummer.errors",
                "robot_drummer.scene_cfg",
                "robot_drummer.options.task",
                "robot_drummer.options.ppo",
                "robot_drummer.options.presets",
                "robot_drummer.options.evaluate",
                "robot_drummer.runs",
                "robot_drummer.cli",
            ],
            ["torch", "mjlab", "warp", "mujoco_warp", "mujoco"],
        ),
    ],
)
def test_pure_modules_load_no_simulator(modules, absent):
    result = _python(
        f"import json, sys\nimport {', '.join(modules)}\nprint(json.dumps([m for m in {absent!r} if m in sys.modules]))"
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1]) == [], f"importing {modules} loaded them"


# --- (d) no import circle through mjlab's task entry point ---------------------------------

FIRST_IMPORTS = [
    "robot_drummer.sim.robot",
    "robot_drummer.tasks.drumming.drumming_env_cfg",
    "robot_drummer.runs",
    "robot_drummer.planner.plan",
    "robot_drummer.native.env",
    "robot_drummer.mdp.terms",
]


@pytest.fixture(scope="module")
def first_import_results() -> dict[str, subprocess.CompletedProcess[str]]:
    """One fresh interpreter per module, all started at once (each import of mjlab takes ~10 s)."""
    code = "import {module}\nfrom mjlab.tasks.registry import list_tasks\nprint('TASKS', ' '.join(list_tasks()))\n"
    procs = {
        module: subprocess.Popen(
            [sys.executable, "-c", code.format(module=module)],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for module in FIRST_IMPORTS
    }
    results = {}
    for module, proc in procs.items():
        out, err = proc.communicate(timeout=300)
        results[module] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    return results


@pytest.mark.slow
@pytest.mark.parametrize("module", FIRST_IMPORTS)
def test_task_registers_whichever_module_comes_first(module, first_import_results):
    result = first_import_results[module]
    assert result.returncode == 0, result.stderr
    assert "Failed to load task package" not in result.stderr, result.stderr
    tasks = next(line for line in result.stdout.splitlines() if line.startswith("TASKS ")).split()[1:]
    assert TASK_ID in tasks, result.stdout
