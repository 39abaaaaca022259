"""infmcm.toolchain once the toolchain is set up (``make setup``)."""

import pytest

from infmcm import toolchain
from infmcm.errors import SetupError


def test_check_passes_without_building(capsys):
    done = toolchain.check(build=False)
    out = capsys.readouterr().out.splitlines()
    assert len(done) == len(toolchain.STEPS) == 4
    assert out == ['[ok] ' + msg for msg in done]
    assert 'Ipopt 3.' in done[0]


def test_check_quiet():
    assert len(toolchain.check(build=False, verbose=False)) == 4


def test_main_no_build_exit_status():
    assert toolchain.main(['--no-build']) == 0


def test_failure_names_the_step(monkeypatch, tmp_path, capsys):
    from pyomo.common import envvar

    # an empty Pyomo config dir: the external function library is "not built"
    monkeypatch.setattr(envvar, 'PYOMO_CONFIG_DIR', str(tmp_path))
    with pytest.raises(SetupError) as info:
        toolchain.check(build=False)
    assert info.value.step == 'external-functions'
    assert '[FAIL] external-functions:' in capsys.readouterr().out
    assert toolchain.main(['--no-build']) == 1
    assert "failed at step 'external-functions'" in capsys.readouterr().err
