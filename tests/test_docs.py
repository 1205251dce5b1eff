"""The documented observation layouts are the ones the code builds."""

from pathlib import Path

from meancrft_rl.envs import UAVEnv, UGVEnv

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_environment_docs_show_the_current_layouts():
    text = (DOCS / "environments.md").read_text()
    assert UGVEnv().observation_layout("ugv").markdown() in text
    assert UAVEnv().observation_layout("uav").markdown() in text


def test_algorithm_docs_list_every_hyperparameter():
    import dataclasses

    from meancrft_rl.algos import MADDPGConfig, MAPPOConfig

    text = (DOCS / "algorithms.md").read_text()
    maddpg, mappo = text.split("## MAPPO")[0].split("## MADDPG")[1], text.split("## MAPPO")[1]
    for section, config in ((maddpg, MADDPGConfig), (mappo, MAPPOConfig)):
        for f in dataclasses.fields(config):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            assert f"| `{f.name}` | `{default!r}` |" in section, f.name


def _pages():
    root = DOCS.parent
    return {p.relative_to(root).as_posix(): p.read_text() for p in [root / "README.md", *sorted(DOCS.rglob("*.md"))]}


def test_docs_name_only_scripts_that_exist():
    import re

    root = DOCS.parent
    for name, text in _pages().items():
        for script in set(re.findall(r"\b((?:benchmarks|experiments)/\w+\.py)\b", text)):
            assert (root / script).exists(), f"{name} names {script}, which does not exist"


def test_docs_state_results_not_their_history():
    """A page states the current result and the command that makes it: no commit hashes,
    no dates of measurements, no notes files that are not in the repository."""
    import re

    for name, text in _pages().items():
        assert not re.search(r"\bcommits? `?[0-9a-f]{7,40}\b", text), name
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b(?!/)", text.replace("runs/2026-12-13", "")), name
        assert "TORCHRL_NOTES" not in text, name
