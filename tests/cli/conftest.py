import pytest
from clikit import write_tiny_config


@pytest.fixture
def tiny_config(tmp_path):
    return write_tiny_config(tmp_path)
