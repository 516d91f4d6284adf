"""Issue 15 item 1: a model's coeffs.in is input, not code.

Nothing of the file reaches LAMMPS but the numbers of hmadem's own pair_coeff /
bond_coeff lines (parsed strictly, commands rebuilt from the numbers). Every tampered
file gets a one-line error naming the file and the line."""

import re

import shutil

import pytest

from hmadem.errors import InputError
from hmadem.lmp.coeffcheck import parse_coefficient_text, read_coefficient_file

from probes import fast, one_line_error

pytestmark = pytest.mark.robustness


@pytest.fixture(scope="module")
def good_text(tiny_model):
    return (tiny_model / "coeffs.in").read_text()


def _first(text, prefix):
    return next(ln for ln in text.splitlines() if ln.startswith(prefix))


def _replace_words(line, changes):
    w = line.split()
    for i, v in changes.items():
        w[i] = v
    return " ".join(w)


# ---- lines appended to a good file: every one is refused, naming the line
APPENDED = [
    "shell touch /tmp/hmadem-pwned",
    "shell rm -rf /",
    "  shell ls",
    "SHELL ls",
    "print hello",
    "print 'pwned' file /tmp/hmadem-pwned",
    "include /etc/passwd",
    "include coeffs.in",
    "variable x equal 1",
    "variable x string ${x}",
    "fix evil all print 1 x",
    "run 0",
    "quit",
    "clear",
    "log /tmp/hmadem-log",
    "write_dump all atom /tmp/hmadem-dump",
    "write_restart /tmp/hmadem-restart",
    "python f here 'import os'",
    "plugin load /tmp/evil.so",
    "pair_style lj/cut 1.0",
    "bond_style harmonic",
    "special_bonds lj 1 1 1",
    "timestep 1",
    "label again",
    "jump SELF again",
    'if "1 > 0" then "shell ls"',
    "next x",
    "read_data /etc/passwd",
    "echo both",
    "units real",
    "mass * 1e30",
    "set group all mass 1e30",
    "delete_atoms group all",
    "displace_atoms all move 1 1 0",
    "velocity all set 1e9 0 0",
    "group evil type 1",
    "${x}",
    "v_x",
    "&",
    "pair_coeff",
    "bond_coeff",
]


@pytest.mark.parametrize("line", APPENDED)
def test_an_appended_command_is_refused_with_file_and_line(good_text, line):
    n = len(good_text.splitlines()) + 1
    with pytest.raises(InputError, match=rf"coeffs\.in, line {n}: "):
        parse_coefficient_text(good_text + line + "\n", "coefficient file x/coeffs.in")


# ---- a pair_coeff line altered: (word index -> new word) or a whole line
PAIR_CHANGES = {
    "types star": {1: "*", 2: "*"},
    "type range": {1: "1*5"},
    "type zero": {1: "0"},
    "type six": {2: "6"},
    "types reversed": "swap",
    "type word": {1: "a"},
    "type float": {1: "1.0"},
    "hertz model": {3: "hertz"},
    "kn nan": {4: "nan"},
    "kn inf": {4: "inf"},
    "kn -inf": {4: "-inf"},
    "kn overflow": {4: "1e999"},
    "kn hex": {4: "0x10"},
    "kn underscore": {4: "1_000"},
    "kn variable": {4: "${kn}"},
    "kn dollar": {4: "$k"},
    "kn v_": {4: "v_kn"},
    "kn immediate": {4: "$(1+1)"},
    "kn negative": {4: "-1"},
    "kn zero": {4: "0"},
    "restitution zero": {5: "0"},
    "restitution above 1": {5: "1.5"},
    "tangential word": {6: "tangent"},
    "tangential model": {7: "mindlin"},
    "kt negative": {8: "-5"},
    "x_gamma_t negative": {9: "-1"},
    "mu negative": {10: "-0.1"},
    "mu word": {10: "NULL"},
    "damping word": {11: "damp"},
    "damping model": {12: "viscoelastic"},
}


@pytest.mark.parametrize("name", sorted(PAIR_CHANGES))
def test_an_altered_pair_line_is_refused(good_text, name):
    line = _first(good_text, "pair_coeff 1 2 ")
    change = PAIR_CHANGES[name]
    if change == "swap":
        bad = _replace_words(line, {1: "2", 2: "1"})
    else:
        bad = _replace_words(line, change)
    n = good_text.splitlines().index(line) + 1
    with pytest.raises(InputError, match=rf"line {n}: "):
        parse_coefficient_text(good_text.replace(line, bad), "coefficient file coeffs.in")


PAIR_LINE_EDITS = {
    "trailing comment": lambda ln: ln + " # fine?",
    "trailing command": lambda ln: ln + " shell ls",
    "continuation": lambda ln: ln + " &",
    "limit_damping twice": lambda ln: ln + " limit_damping",
    "a word missing": lambda ln: ln.replace(" tangential", ""),
    "a number missing": lambda ln: " ".join(ln.split()[:-4] + ln.split()[-3:]),
    "tab separated": lambda ln: ln.replace(" ", "\t"),
    "non-ASCII digit": lambda ln: ln.replace("hooke", "hooke\u00a0"),
    "NUL byte": lambda ln: ln.replace("hooke", "hoo\x00ke"),
    "semicolon": lambda ln: ln.replace(" hooke", "; hooke"),
    "quoted": lambda ln: ln.replace(" hooke", ' "hooke"'),
}


@pytest.mark.parametrize("name", sorted(PAIR_LINE_EDITS))
def test_a_pair_line_with_more_or_less_is_refused(good_text, name):
    line = _first(good_text, "pair_coeff 2 2 ")
    n = good_text.splitlines().index(line) + 1
    bad_text = good_text.replace(line, PAIR_LINE_EDITS[name](line))
    with pytest.raises(InputError, match=rf"line {n}: "):
        parse_coefficient_text(bad_text, "coefficient file coeffs.in")


BOND_EDITS = {
    "eleven numbers": lambda ln: " ".join(ln.split()[:-1]),
    "thirteen numbers": lambda ln: ln + " 1",
    "type zero": lambda ln: _replace_words(ln, {1: "0"}),
    "type four": lambda ln: _replace_words(ln, {1: "4"}),
    "type star": lambda ln: _replace_words(ln, {1: "*"}),
    "kr negative": lambda ln: _replace_words(ln, {2: "-391000000"}),
    "kr zero": lambda ln: _replace_words(ln, {2: "0"}),
    "ks nan": lambda ln: _replace_words(ln, {3: "nan"}),
    "kb negative": lambda ln: _replace_words(ln, {5: "-1"}),
    "fcr zero": lambda ln: _replace_words(ln, {6: "0"}),
    "tcb inf": lambda ln: _replace_words(ln, {9: "inf"}),
    "gamma_n negative": lambda ln: _replace_words(ln, {10: "-1"}),
    "gamma_t variable": lambda ln: _replace_words(ln, {13: "${g}"}),
    "trailing shell": lambda ln: ln + " shell ls",
    "continuation": lambda ln: ln + " &",
}


@pytest.mark.parametrize("name", sorted(BOND_EDITS))
def test_an_altered_bond_line_is_refused(good_text, name):
    line = _first(good_text, "bond_coeff 2 ")
    n = good_text.splitlines().index(line) + 1
    with pytest.raises(InputError, match=rf"line {n}: "):
        parse_coefficient_text(good_text.replace(line, BOND_EDITS[name](line)),
                               "coefficient file coeffs.in")


def test_a_negative_stiffness_is_named_as_such(good_text):
    line = _first(good_text, "bond_coeff 2 ")
    with pytest.raises(InputError, match="kr must be positive.*positive stiffness"):
        parse_coefficient_text(good_text.replace(line, _replace_words(line, {2: "-1"})))


@pytest.mark.parametrize("which", ["pair_coeff 3 5 ", "pair_coeff 1 1 ", "bond_coeff 3 ",
                                   "bond_coeff 1 "])
def test_a_missing_line_is_named(good_text, which):
    line = _first(good_text, which)
    with pytest.raises(InputError, match="missing"):
        parse_coefficient_text(good_text.replace(line + "\n", ""))


@pytest.mark.parametrize("which", ["pair_coeff 4 5 ", "bond_coeff 3 "])
def test_a_repeated_line_is_refused(good_text, which):
    line = _first(good_text, which)
    with pytest.raises(InputError, match="given twice"):
        parse_coefficient_text(good_text + line + "\n")


def test_a_comment_ending_in_a_continuation_mark_is_refused(good_text):
    # LAMMPS would glue the next line to the comment
    with pytest.raises(InputError, match="continuation"):
        parse_coefficient_text("# harmless? &\n" + good_text)


@pytest.mark.parametrize("content", [b"", b"\x00\x01\x02" * 100, b"\xff\xfe pair_coeff",
                                     b"# only a comment\n"])
def test_empty_binary_or_undecodable_files_are_refused(tmp_path, content):
    f = tmp_path / "coeffs.in"
    f.write_bytes(content)
    with pytest.raises(InputError, match=re.escape(str(f))):
        read_coefficient_file(f)


def test_a_huge_file_is_refused_without_reading_it_all(tmp_path):
    f = tmp_path / "coeffs.in"
    f.write_bytes(b"#" * (2 << 20))
    with pytest.raises(InputError, match="larger than"):
        read_coefficient_file(f)


@pytest.mark.parametrize("kind", ["directory", "missing", "fifo"])
def test_a_coefficient_path_that_is_not_a_file_is_refused(tmp_path, kind):
    import os

    f = tmp_path / "coeffs.in"
    if kind == "directory":
        f.mkdir()
    elif kind == "fifo":
        os.mkfifo(f)
    with pytest.raises(InputError):
        if kind == "fifo":  # the driver checks is_file() before reading
            from hmadem.lmp.folder import ModelFolder

            ModelFolder(tmp_path, coeffs=f)
        else:
            read_coefficient_file(f)


def test_hmadem_files_parse_and_rebuild_to_the_same_springs(tiny_model):
    from hmadem.lmp.springs import parse_coefficients

    cs = read_coefficient_file(tiny_model / "coeffs.in")
    a = parse_coefficients((tiny_model / "coeffs.in").read_text())
    b = parse_coefficients(cs.text())
    assert a.pair == b.pair and a.bond == b.bond
    assert len(cs.commands()) == 15 + 3
    assert all(c.split()[0] in ("pair_coeff", "bond_coeff") for c in cs.commands())


# ---- the real route: hmadem run on a model whose coeffs.in was tampered with (refused
# by model.json's hashes), and on a tampered coefficient file given to the run (the
# supported route for other coefficients: checked strictly)
@pytest.mark.lammps
@pytest.mark.parametrize("evil", ["shell touch {marker}", "print 'x' file {marker}"])
def test_a_tampered_model_never_runs_its_command(model_copy, tmp_path, evil):
    from hmadem.lmp.driver import run_protocol

    marker = tmp_path / "pwned"
    with open(model_copy / "coeffs.in", "a") as fh:
        fh.write(evil.format(marker=marker) + "\n")
    with pytest.raises(InputError, match=r"coeffs\.in changed since the model was built"):
        run_protocol("modulus", model_copy, tmp_path / "run", fast())
    own = tmp_path / "own.in"
    shutil.copy(model_copy / "coeffs.in", own)
    with pytest.raises(InputError, match=r"own\.in, line \d+: "):
        run_protocol("modulus", model_copy, tmp_path / "run", fast(), coeffs=own)
    assert not marker.exists()
    assert not (tmp_path / "run").exists()  # nothing was started, no folder left


@pytest.mark.lammps
def test_cli_run_of_a_tampered_model_is_one_line_and_rc_1(tiny_model, tmp_path, capsys):
    from hmadem.cli import main

    marker = tmp_path / "pwned"
    own = tmp_path / "coeffs.in"
    own.write_text((tiny_model / "coeffs.in").read_text() + f"shell touch {marker}\n")
    rc = main(["run", "modulus", str(tiny_model), "-o", str(tmp_path / "run"), "--no-progress",
               "--coeffs", str(own)])
    assert rc == 1
    line = one_line_error(capsys, "run")
    assert "coeffs.in, line" in line and "'shell touch" in line
    assert not marker.exists()


@pytest.mark.lammps
def test_lammps_gets_the_rebuilt_commands_not_the_file(tiny_model, tmp_path):
    """A comment in a coefficient file never reaches LAMMPS: the run includes its own
    rebuilt coeffs.checked.in, and the run gives what the untouched model gives."""
    from hmadem.lmp.driver import run_protocol

    text = (tiny_model / "coeffs.in").read_text()
    own = tmp_path / "coeffs.in"
    own.write_text("# a comment that LAMMPS must never see: $x\n" + text)
    rec = run_protocol("uniaxial", tiny_model, tmp_path / "run", fast(restart_every_chunks=0),
                       coeffs=own)
    log = (tmp_path / "run" / "log.lammps").read_text()
    assert "coeffs.checked.in" in log and "must never see" not in log
    checked = (tmp_path / "run" / "coeffs.checked.in").read_text()
    assert "must never see" not in checked
    assert rec.info["steps"] > 0
