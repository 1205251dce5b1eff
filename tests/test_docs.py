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
