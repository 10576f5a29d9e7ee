"""The mutation-testing configuration judges mutants with every integration test of the core."""

from __future__ import annotations

import tomllib

from conftest import REPO


def test_every_core_test_target_judges_the_mutants() -> None:
    doc = tomllib.loads((REPO / ".cargo" / "mutants.toml").read_text(encoding="utf-8"))
    args = doc["additional_cargo_test_args"]
    listed = {args[i + 1] for i, a in enumerate(args[:-1]) if a == "--test"}
    targets = {p.stem for p in (REPO / "crates" / "blucy-core" / "tests").glob("*.rs")}
    # The no-allocation guard asserts a property of the build (no heap use), not of the numbers.
    assert listed == targets - {"no_alloc"}, (sorted(targets - listed), sorted(listed - targets))
    assert "--lib" in args
    # What the configuration says is mutated exists.
    for glob in doc["examine_globs"]:
        assert list(REPO.glob(glob)), glob
