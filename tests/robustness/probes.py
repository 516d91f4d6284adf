"""Helpers of the robustness probes (imported by the test modules)."""


def fast(**kw):
    """RunSettings of a short run: 6 chunks, a restart every 2."""
    from hmadem.lmp.driver import RunSettings

    base = dict(progress=False, max_chunks=6, restart_every_chunks=2)
    base.update(kw)
    return RunSettings(**base)


def one_line_error(capsys, command: str) -> str:
    """The stderr of a failed CLI call: exactly one ``hmadem CMD: error: ...`` line
    (no traceback); returns that line."""
    err = capsys.readouterr().err.strip().splitlines()
    assert err, "no error message"
    assert err[0].startswith(f"hmadem {command}: error: "), err
    assert not any("Traceback" in ln for ln in err), err
    return err[0]
