"""DESIGN's rule: the robot's mind (cmdash_team) never imports the simulator or the policies."""

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FORBIDDEN = {"envs", "policies", "pymunk", "pygame"}


def test_cmdash_team_sources_import_no_simulator_module():
    offenders = []
    for path in (ROOT / "cmdash_team").rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            else:
                continue
            offenders += [f"{path.relative_to(ROOT)}: {m}" for m in mods if m.split(".")[0] in FORBIDDEN]
    assert offenders == []


def test_importing_every_cmdash_team_module_loads_no_simulator_module():
    code = (
        "import importlib, pkgutil, sys, cmdash_team\n"
        "for m in pkgutil.walk_packages(cmdash_team.__path__, 'cmdash_team.'):\n"
        "    importlib.import_module(m.name)\n"
        f"bad = sorted(k for k in sys.modules if k.split('.')[0] in {sorted(FORBIDDEN)!r})\n"
        "print(bad); assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
