"""Print every dependency of pyproject.toml pinned to its declared lower bound (">=" read as "==").

Used by .ci/versions (the "oldest" leg) and .ci/wheel (WHEEL_VERSIONS=oldest) as pip's constraints.
"""

import re
import tomllib

with open("pyproject.toml", "rb") as file:
    dependencies = tomllib.load(file)["project"]["dependencies"]
for requirement in dependencies:
    name, bound = re.fullmatch(r"([A-Za-z0-9_.-]+)>=([0-9.]+)", requirement.replace(" ", "")).groups()
    print(f"{name}=={bound}")
