"""The CLI as a user types it: output, exit codes, bad input (one line, exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from app.cli import main
from app.sim import trace as trace_io


def vservo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, timeout=120
    )


def test_lessons_table(capsys) -> None:
    assert main(["lessons"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["id", "section", "title"]
    assert any(line.startswith("5d-resolved-rate") and "V-D" in line for line in out)


def test_run_json_converges_on_the_panda_as_typed() -> None:
    done = vservo("run", "5d-resolved-rate", "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["params"]["robot"] == "panda"
    assert result["metrics"]["converged"] is True
    assert result["metrics"]["final_position_error_mm"] < 2.0


def test_run_table_and_trace_files(tmp_path, capsys) -> None:
    for suffix in (".npz", ".csv"):
        out = tmp_path / f"run{suffix}"
        code = main(["run", "5d-resolved-rate", "--set", "robot=ideal", "--set", "gain=1",
                     "--out", str(out)])  # fmt: skip
        assert code == 0
        text = capsys.readouterr().out
        assert "converged" in text and str(out) in text
        loaded = trace_io.load(out)
        assert loaded.meta["params"]["gain"] == 1.0
        assert loaded.meta["lesson"] == "5d-resolved-rate"
        assert loaded.stop_reason == "converged"
        assert loaded.q.shape[1] == 0  # the ideal device has no joints
    a = trace_io.load(tmp_path / "run.npz")
    b = trace_io.load(tmp_path / "run.csv")
    np.testing.assert_array_equal(a.T_cam_target, b.T_cam_target)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "5d-resolvd-rate"], "did you mean 5d-resolved-rate"),
        (["run", "5d-resolved-rate", "--set", "gian=1"], "did you mean gain"),
        (["run", "5d-resolved-rate", "--set", "gain=100"], "out of range: 0 to 10 1/s"),
        (["run", "5d-resolved-rate", "--set", "gain=fast"], "expected a float"),
        (["run", "5d-resolved-rate", "--set", "delay_frames=1.5"], "expected an int"),
        (["run", "5d-resolved-rate", "--set", "robot=ur5"], "one of panda | ideal"),
        (["run", "5d-resolved-rate", "--set", "start=1,2,3"], "6 numbers"),
        (["run", "5d-resolved-rate", "--set", "gain"], "KEY=VALUE"),
        (["run", "5d-resolved-rate", "--out", "/nonexistent/dir/t.npz"], "does not exist"),
        (["run", "5d-resolved-rate", "--out", "trace.txt"], ".npz or .csv"),
        (["check", "no-such-lesson"], "no lesson"),
        (["run", "5d-resolved-rate", "--video", "/nonexistent/dir/run.mp4"], "does not exist"),
        (["run", "5d-resolved-rate", "--video", "run.avi"], "a video is written as .mp4"),
        (["run", "5d-resolved-rate", "--plots", "plots.jpg"], "plots are written as .png"),
        (["run", "5d-resolved-rate", "--fps", "10"], "--fps goes with --video"),
        (["run", "5d-resolved-rate", "--video", "r.mp4", "--fps", "0"], "expected 0.1 to 120"),
        (["run", "5d-resolved-rate", "--video", "r.mp4", "--every", "0"], "1 or more samples"),
        (["run", "5d-resolved-rate", "--video", "r.mp4", "--plots", "r.mp4"], ".png"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, capsys) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_unwritable_out_as_typed(tmp_path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    done = vservo("run", "5d-resolved-rate", "--out", str(locked / "t.npz"))
    locked.chmod(0o700)
    if done.returncode == 0:  # root ignores directory permissions
        pytest.skip("running as root: permissions are not enforced")
    assert done.returncode == 2 and "not writable" in done.stderr
    assert "Traceback" not in done.stderr


def test_unwritable_out_is_refused_before_the_run(tmp_path, capsys) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("")
    assert main(["run", "5d-resolved-rate", "--out", str(a_file / "t.npz")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_stopped_run_reports_its_reason(capsys) -> None:
    code = main(["run", "5d-resolved-rate", "--set", "robot=ideal", "--set", "jacobian=mean",
                 "--set", "start=0,0,0.75,0,0,180", "--json"])  # fmt: skip
    assert code == 0
    metrics = json.loads(capsys.readouterr().out)["metrics"]
    assert metrics["converged"] is False
    assert "singular" in metrics["stop_reason"]


def test_check_one_lesson_prints_one_line_per_check(capsys) -> None:
    assert main(["check", "5d-resolved-rate"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert all(line.startswith("PASS  5d-resolved-rate/") for line in lines[:-1])
    assert lines[-1] == f"{len(lines) - 1} passed, 0 failed"


def test_help_params_lists_every_parameter(capsys) -> None:
    assert main(["run", "5d-resolved-rate", "--help-params"]) == 0
    out = capsys.readouterr().out
    for name in ("gain", "delay_frames", "hand_eye_error_deg", "start"):
        assert name in out


def test_a_scene_in_time_reports_why_it_stopped_and_a_static_scene_does_not(capsys) -> None:
    assert main(["run", "5e-stereo-point", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["stop_reason"] == "converged"
    assert main(["run", "5e-stereo-point", "--set", "gain=0.1", "--json"]) == 0  # 300 steps
    assert json.loads(capsys.readouterr().out)["metrics"]["stop_reason"] == "running"
    assert main(["run", "2a-transforms", "--json"]) == 0
    assert "stop_reason" not in json.loads(capsys.readouterr().out)["metrics"]


@pytest.mark.parametrize("args", [["lessons"], ["run", "2a-transforms", "--json"]])
def test_a_reader_that_stops_early_is_no_error(args) -> None:
    """``vservo lessons | head -c 20``: the pipe closes; no BrokenPipeError traceback."""
    cmd = [sys.executable, "-m", "app", *args]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        assert proc.stdout.read(20)
        proc.stdout.close()  # what head does after its bytes
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=120) == 0 and "Traceback" not in err, err


def test_help_params_aligns_its_columns_and_prints_whole_numbers(capsys) -> None:
    assert main(["run", "5d-resolved-rate", "--help-params"]) == 0
    rows = capsys.readouterr().out.splitlines()[1:]
    seed = next(row for row in rows if row.split()[0] == "seed")
    assert "0 to 2147483647" in seed
    starts = {row.index(" live ") if " live " in row else row.index(" resets ") for row in rows}
    assert len(starts) == 1, "the effect column starts at one place in every row"


def test_a_headless_scene_in_time_ends_done_not_running(capsys) -> None:
    assert main(["run", "5c-inverse-and-null-space", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)["metrics"]
    assert metrics["stop_reason"].startswith("done: the headless run's 100 samples")


def test_serve_set_needs_a_lesson_and_checks_its_values() -> None:
    alone = vservo("serve", "--no-browser", "--set", "gain=2")
    assert alone.returncode == 2 and "--set needs --lesson" in alone.stderr
    bad = vservo("serve", "--no-browser", "--lesson", "5d-resolved-rate", "--set", "gain=20")
    assert bad.returncode == 2 and "gain=20 is out of range" in bad.stderr


def test_run_writes_a_video_and_the_plots_as_typed(tmp_path) -> None:
    import cv2

    from app.imaging.slide import plots_layout

    video, plots = tmp_path / "run.mp4", tmp_path / "plots.png"
    done = vservo("run", "5d-resolved-rate", "--set", "robot=ideal", "--video", str(video),
                  "--every", "40", "--fps", "10", "--plots", str(plots), "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["metrics"]["converged"] is True, "the same run as without a video"
    said = result["video"]
    assert said["frames"] == 328 // 40 + 2  # the start, every 40th sample, the end (328)
    assert said["fps"] == 10 and "every 40 samples" in said["taken"]
    capture = cv2.VideoCapture(str(video))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == said["frames"]
    assert (capture.get(cv2.CAP_PROP_FRAME_WIDTH), capture.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (
        said["width"],
        said["height"],
    )
    assert capture.get(cv2.CAP_PROP_FPS) == 10
    capture.release()
    image = cv2.imread(str(plots))
    w, h = plots_layout(3).size_px  # 5d's three plots
    assert image.shape == (h, w, 3)


def test_a_video_of_a_scene_without_time_is_refused_before_anything_is_written(tmp_path, capsys):
    video = tmp_path / "still.mp4"
    assert main(["run", "2c-projection", "--video", str(video)]) == 2
    err = capsys.readouterr().err
    assert "scene without time" in err and "--plots FILE.png saves its plots" in err
    assert not video.exists()
    assert main(["run", "2a-transforms", "--plots", str(tmp_path / "p.png")]) == 2
    assert "shows no plots" in capsys.readouterr().err


def test_a_video_into_a_file_that_is_a_directory_is_refused_as_typed(tmp_path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("")
    done = vservo("run", "5d-resolved-rate", "--video", str(a_file / "run.mp4"))
    assert done.returncode == 2 and "does not exist" in done.stderr
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1


def test_bench_runner_prints_the_achieved_speeds(monkeypatch, capsys) -> None:
    """`vservo bench --runner --quick --json`: the runner benchmark's figures, one JSON object."""
    from benchmarks import runner_speed

    asked = {}

    def fake_run(window_s: float = 6.0, best_of: int = 3, **_):
        asked.update(window_s=window_s, best_of=best_of)
        return {"5d_panda_x4": {"achieved": 3.9, "views_per_s": 8.0, "all_achieved": [3.9],
                                "stopped": False}}  # fmt: skip

    monkeypatch.setattr(runner_speed, "run", fake_run)
    assert main(["bench", "--runner", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["5d_panda_x4"]["achieved"] == 3.9 and "machine" in out
    assert asked == {"window_s": 2.0, "best_of": 1}


def test_bench_batch_and_the_trackers_print_their_figures(monkeypatch, capsys) -> None:
    """`vservo bench --batch --quick --json`, and the plain bench's tracker figures (VI)."""
    from benchmarks import batch_runs, edge_window, ibvs_steps, ssd_window

    monkeypatch.setattr(batch_runs, "run", lambda quick=False: {"batch_map_50x50_s": 1.2})
    assert main(["bench", "--batch", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["batch_map_50x50_s"] == 1.2 and "machine" in out
    monkeypatch.setattr(ibvs_steps, "run_all", lambda quick=False: {"ibvs_step_us_4pts": 9.0})
    monkeypatch.setattr(edge_window, "run", lambda quick=False: {"edge_window_us": 51.0})
    ssd = {"ssd_update_us_32": 48.0, "lk_opencv_us_32": 60.0}
    monkeypatch.setattr(ssd_window, "run", lambda quick=False: ssd)
    assert main(["bench", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["edge_window_us"] == 51.0 and out["lk_opencv_us_32"] == 60.0


# --- serve --video (app/course/frame_feed.py): checked before anything starts -------------
@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: "/nonexistent", "--video /nonexistent: no such file or directory /nonexistent"),
        (lambda d: str(d), "no image files in the directory"),
        (lambda d: str(d / "img.%04d.png"), "no files match the pattern"),
        (lambda d: "/dev/video9", "camera /dev/video9 does not open"),
    ],
)
def test_serve_video_bad_input_is_one_line_and_exit_2(make, message, tmp_path, capsys) -> None:
    from app.course.frame_feed import video_spec

    assert main(["serve", "--no-browser", "--video", make(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and captured.err.startswith("vservo: --video ")
    assert message in captured.err and "Traceback" not in captured.err
    assert "the course is at" not in captured.out  # no server was started
    assert video_spec() is None


def _fake_server(monkeypatch) -> dict:
    """`_serve` up to the server: Course records what it was given and the video in force,
    then stands for Ctrl-C (no server, no signal handlers changed)."""
    import signal

    from app.course import frame_feed
    from app.ui import server

    seen: dict = {}

    class Course:
        def __init__(self, host, port, lesson_id, values=None):
            seen.update(lesson_id=lesson_id, values=values, video=frame_feed.video_spec())
            raise KeyboardInterrupt

    monkeypatch.setattr(server, "Course", Course)
    monkeypatch.setattr(signal, "signal", lambda *a: None)
    monkeypatch.setattr(frame_feed, "_spec", None)  # whatever a test sets is undone
    return seen


def test_serve_video_is_set_before_the_server_starts(monkeypatch, tmp_path, capsys) -> None:
    import cv2

    seen = _fake_server(monkeypatch)
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), np.full((24, 32), 50 * k, np.uint8))
    assert main(["serve", "--no-browser", "--video", str(tmp_path)]) == 130
    assert seen == {"lesson_id": None, "values": None, "video": str(tmp_path)}
    out = capsys.readouterr().out
    assert out.startswith(f"vservo: --video: 3 images from the directory {tmp_path}")


def _lesson_with_images():
    from app.course.lesson import all_lessons

    for lesson in all_lessons().values():
        if any(p.name == "images" for p in lesson.params):
            return lesson
    pytest.skip("no lesson has the images parameter yet")


def test_serve_video_with_a_tracking_lesson_opens_it_on_the_video(monkeypatch, tmp_path) -> None:
    import cv2

    lesson = _lesson_with_images()
    seen = _fake_server(monkeypatch)
    cv2.imwrite(str(tmp_path / "f.png"), np.zeros((240, 320), np.uint8))
    args = ["serve", "--no-browser", "--lesson", lesson.id, "--video", str(tmp_path)]
    assert main(args) == 130
    assert seen["values"]["images"] == "video"
    assert main([*args, "--set", "images=rendered"]) == 130  # said otherwise: as said
    assert seen["values"]["images"] == "rendered"


def test_serve_set_images_video_needs_a_video(capsys) -> None:
    lesson = _lesson_with_images()
    assert main(["serve", "--no-browser", "--lesson", lesson.id, "--set", "images=video"]) == 2
    err = capsys.readouterr().err
    assert err == "vservo: --set images=video needs --video PATH (the images to track)\n"
