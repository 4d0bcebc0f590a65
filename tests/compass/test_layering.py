"""compass/ imports nothing of plant/, envs/ or autopilot/ (plant and compass meet only in envs)."""

import ast
from pathlib import Path

import compass

FORBIDDEN = {"plant", "envs", "autopilot"}


def test_compass_imports_no_other_package_of_the_project():
    root = Path(compass.__file__).parent
    offenders = []
    for path in sorted(root.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in FORBIDDEN]
    assert len(list(root.glob("*.py"))) >= 8
    assert offenders == []
