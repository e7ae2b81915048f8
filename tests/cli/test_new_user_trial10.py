"""What a tenth new user's trial found at the boundary (a fresh clone, their own inputs):
each refusal or message as it now reads, with the reason it changed."""

from gaitopt.cli import main
from gaitopt.model.shipped import PROBLEMS, TRIAL, TRIAL_MASS


def one_line(err: str) -> str:
    (line,) = err.splitlines()
    return line


def test_two_outputs_or_an_output_and_an_input_naming_one_file_are_refused_before_the_work(tmp_path, capsys):
    """`rollover --foot-table same.toml --problem same.toml` wrote both and kept only the
    walker; `fit-foot --out` onto its own keel problem would replace it."""
    same = tmp_path / "same.toml"
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--kind", "arc", "--foot-table", str(same),
                 "--problem", str(same)]) == 2
    assert "--problem " + str(same) + ": the same file as --foot-table" in one_line(capsys.readouterr().err)
    assert not same.exists()
    keel = tmp_path / "keel.toml"
    keel.write_text((PROBLEMS / "feet" / "esar_1.toml").read_text())
    link = tmp_path / "link.toml"
    link.symlink_to(keel)
    assert main(["fit-foot", str(keel), "--rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--out",
                 str(link)]) == 2
    assert "the same file as the keel problem" in one_line(capsys.readouterr().err)
    assert keel.read_text() == (PROBLEMS / "feet" / "esar_1.toml").read_text()
