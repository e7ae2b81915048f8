"""Files written atomically (`atomic_path`): a path that cannot be written is an
OutputError naming the path asked for (never the temporary file beside it), a failed
write leaves nothing behind, and a failure inside the write names the target."""

import errno

import pytest

from gaitopt.base.files import OutputError, atomic_path, check_output_folder, write_text


@pytest.mark.parametrize("where, fragment", [
    (lambda tmp: tmp / "a_file" / "x.json", "is not a folder"),
    (lambda tmp: "/proc/x.json", "cannot create files in '/proc'"),
])
def test_a_path_that_cannot_be_written_is_one_output_error_naming_it(tmp_path, where, fragment):
    (tmp_path / "a_file").write_text("in the way\n")
    path = where(tmp_path)
    with pytest.raises(OutputError) as error:
        write_text(path, "text")
    assert fragment in str(error.value) and "\n" not in str(error.value)
    assert str(error.value).startswith(str(path)) and "/." not in str(error.value)


def test_a_failure_inside_the_write_names_the_target_and_leaves_nothing(tmp_path):
    target = tmp_path / "table.csv"
    with pytest.raises(OSError) as error:
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    assert error.value.filename == str(target) and error.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_names_the_target_too(tmp_path):
    """A new user's trial: a full disk's error names no file (a write() fails, not an
    open()), and the command said only "writing the output: No space left on device"."""
    target = tmp_path / "gait.json"
    with pytest.raises(OSError) as error:
        with atomic_path(target):
            raise OSError(errno.ENOSPC, "No space left on device")
    assert error.value.filename == str(target) and list(tmp_path.iterdir()) == []


def test_a_symbolic_link_is_written_through(tmp_path):
    """Writing to a link replaced the link by a file; it now writes the file it points to."""
    (tmp_path / "figures").mkdir()
    link = tmp_path / "latest.png"
    link.symlink_to(tmp_path / "figures" / "fig.png")
    write_text(link, "new")
    assert link.is_symlink() and (tmp_path / "figures" / "fig.png").read_text() == "new"


@pytest.mark.parametrize("empty", ["", "  "])
def test_an_empty_output_path_is_refused_not_taken_for_this_folder(empty):
    """`--out ''` wrote a figure set into the current folder (a new user's trial)."""
    with pytest.raises(OutputError, match="an empty path"):
        check_output_folder(empty, what="--out ''")


def test_a_new_output_folder_named_like_a_file_is_refused(tmp_path):
    """`sweep-report --out rep/x.png` made a folder named x.png (a new user's trial); an
    existing folder of that name, or a folder name with another dot, is still taken."""
    with pytest.raises(OutputError, match=r"'.*x\.png' is named like a \.png file"):
        check_output_folder(tmp_path / "rep" / "x.png", what="--out")
    assert not (tmp_path / "rep").exists()
    (tmp_path / "old.png").mkdir()
    assert check_output_folder(tmp_path / "old.png") == tmp_path / "old.png"
    assert check_output_folder(tmp_path / "results.v2") == tmp_path / "results.v2"


@pytest.mark.parametrize("empty", ["", "  "])
def test_an_empty_output_file_is_refused(empty):
    """`animate --out ''` said "'.' is a folder, not a file" (a new user's trial)."""
    from gaitopt.base.files import check_output

    with pytest.raises(OutputError, match="--out: an empty path; name a file"):
        check_output(empty, what="--out")


def test_a_link_to_a_device_or_pipe_is_refused_not_replaced(tmp_path):
    """A new user's trial (as root): `--save full.json`, a link to /dev/full, made /dev/full
    a regular file, and a link to a FIFO did the same to the FIFO: the file written beside
    the target was renamed onto it.  Both checks refuse it, before and at the write."""
    import os

    from gaitopt.base.files import check_output

    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    link = tmp_path / "out.csv"
    link.symlink_to(pipe)
    for path in (pipe, link):
        with pytest.raises(OutputError, match="not a regular file"):
            check_output(path, (".csv",))
        with pytest.raises(OutputError, match="not a regular file"):
            write_text(path, "text")
    assert pipe.is_fifo() and sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "pipe"]


def test_a_link_to_a_file_without_suffix_is_written_in_the_links_format(tmp_path):
    """`animate --out walk.gif`, a link to a file without a suffix, was an internal error: the
    temporary file took the target's (empty) suffix, which the GIF writer did not know."""
    target = tmp_path / "target_noext"
    target.write_text("old")
    link = tmp_path / "walk.gif"
    link.symlink_to(target)
    with atomic_path(link) as tmp:
        assert tmp.suffix == ".gif" and tmp.parent == tmp_path
        tmp.write_text("new")
    assert target.read_text() == "new" and link.is_symlink()


def test_a_loop_of_links_and_a_link_into_a_file_are_refused_before_the_work(tmp_path):
    """A new user's trial: a loop of links was an internal error after the work, and a link
    whose target's folder is a file passed the check made before it."""
    from gaitopt.base.files import check_output

    (tmp_path / "a.json").symlink_to(tmp_path / "b.json")
    (tmp_path / "b.json").symlink_to(tmp_path / "a.json")
    (tmp_path / "real.csv").write_text("x")
    (tmp_path / "bad.json").symlink_to(tmp_path / "real.csv" / "x.json")
    with pytest.raises(OutputError, match="a loop of symbolic links"):
        check_output(tmp_path / "a.json", (".json",))
    with pytest.raises(OutputError, match="a loop of symbolic links"):
        write_text(tmp_path / "a.json", "text")
    with pytest.raises(OutputError, match="is not a folder"):
        check_output(tmp_path / "bad.json", (".json",))


def test_a_name_too_long_for_the_system_is_bad_input_naming_the_option(tmp_path, capsys):
    """A new user's trial: a 300-character file name (the system's limit is 255) exited 1 as
    if a disk were full, without naming the option; as an output or a problem file it is
    bad input (exit 2), named."""
    from gaitopt.base.files import check_output
    from gaitopt.cli import main

    long = tmp_path / ("a" * 300 + ".png")
    with pytest.raises(OutputError, match="--plot .*File name too long"):
        check_output(long, (".png",), what=f"--plot {long}")
    with pytest.raises(OutputError, match="File name too long"):
        check_output_folder(tmp_path / ("b" * 300))
    assert main(["solve", "goswami", "--plot", str(long)]) == 2
    assert "--plot" in capsys.readouterr().err
    assert main(["check", str(tmp_path / ("c" * 300 + ".toml"))]) == 2
    assert "cannot read the problem file (File name too long)" in capsys.readouterr().err
