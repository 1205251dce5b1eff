"""The documented observation layouts are the ones the code builds."""

from pathlib import Path

from meancrft_rl.envs import UAVEnv, UGVEnv

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_environment_docs_show_the_current_layouts():
    text = (DOCS / "environments.md").read_text()
    assert UGVEnv().observation_layout("ugv").markdown() in text
    assert UAVEnv().observation_layout("uav").markdown() in text
