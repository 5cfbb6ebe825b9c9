"""Videos, encoding and comparison grids, and the metering indices in overlays and panels (workbench.render)."""
from __future__ import annotations

import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import imageio.v2 as imageio  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from render_helpers import MM, moving_snapshots, renderer  # noqa: E402
from workbench.errors import UserError  # noqa: E402
from workbench.render import ComparisonVideo, VideoWriter, compose_grid, render_video  # noqa: E402
from workbench.snapshot import disks_snapshot  # noqa: E402


# ---------------------------------------------------------------- video
def test_video_reads_back_with_frame_count_size_and_poster(tmp_path):
    path = render_video(moving_snapshots(6), tmp_path / "run.mp4", renderer(resolution=(322, 242)), fps=10)
    assert path == tmp_path / "run.mp4"
    reader = imageio.get_reader(path)
    frames = [f for f in reader]
    reader.close()
    assert len(frames) == 6
    assert frames[0].shape == (242, 322, 3)
    poster = imageio.imread(tmp_path / "run_poster.png")
    assert poster.shape == (242, 322, 3)
    assert not list(tmp_path.glob(".*partial*"))


def test_yuv420_conversion_matches_bt601_limited_range():
    from workbench.render import raster

    rng = np.random.default_rng(3)
    height, width = 6, 8
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    rgb[0, 0:2] = rgb[1, 0:2] = 255  # a white and a black 2x2 block: the range ends
    rgb[0, 2:4] = rgb[1, 2:4] = 0
    out = np.zeros(width * height * 3 // 2, dtype=np.uint8)
    raster.rgb_to_yuv420(rgb.reshape(-1), width, height, raster.lanes(), out)
    f = rgb.astype(np.float64)
    y = 16 + (65.738 * f[..., 0] + 129.057 * f[..., 1] + 25.064 * f[..., 2]) / 256
    u = 128 + (-37.945 * f[..., 0] - 74.494 * f[..., 1] + 112.439 * f[..., 2]) / 256
    v = 128 + (112.439 * f[..., 0] - 94.154 * f[..., 1] - 18.285 * f[..., 2]) / 256
    block = lambda c: c.reshape(height // 2, 2, width // 2, 2).mean(axis=(1, 3))  # noqa: E731
    planes = np.split(out.astype(np.float64), [width * height, width * height * 5 // 4])
    assert np.abs(planes[0].reshape(height, width) - y).max() <= 1.0
    assert np.abs(planes[1].reshape(height // 2, width // 2) - block(u)).max() <= 1.0
    assert np.abs(planes[2].reshape(height // 2, width // 2) - block(v)).max() <= 1.0
    assert planes[0][0] == 235 and planes[0][2] == 16 and planes[1][0] == planes[2][0] == 128


def test_encoder_dying_mid_video_is_reported_and_the_partial_file_removed(tmp_path):
    class DeadPipe:
        def send(self, _):
            raise BrokenPipeError("[Errno 32] Broken pipe")

        def close(self):
            pass

    frame = renderer(resolution=(320, 240))
    snaps = moving_snapshots(8)
    with pytest.raises(UserError, match="ffmpeg stopped"):
        with VideoWriter(tmp_path / "dies.mp4", fps=10) as video:
            video.append_snapshot(frame, snaps[0])
            video._pipe._sink = DeadPipe()  # the encoder goes away after the first frame
            for snap in snaps[1:]:
                video.append_snapshot(frame, snap)
    assert not (tmp_path / "dies.mp4").exists() and not list(tmp_path.glob(".*partial*"))


def test_failing_renders_do_not_use_up_the_encoder_buffers(tmp_path):
    import threading

    real = renderer(resolution=(320, 240))

    class Flaky:  # a renderer that fails on every other snapshot
        resolution, writes_yuv420 = real.resolution, True

        def render(self, snapshot, yuv420=None):
            if snapshot is None:
                raise UserError("bad snapshot")
            return real.render(snapshot, yuv420=yuv420)

    snaps = moving_snapshots(3)
    done = []

    def write():
        with VideoWriter(tmp_path / "flaky.mp4", fps=10) as video:
            video.append_snapshot(Flaky(), snaps[0])
            for snap in [None] * 5 + snaps[1:]:  # more failures than buffers in flight
                try:
                    video.append_snapshot(Flaky(), snap)
                except UserError:
                    pass
        done.append(video.frame_count)

    worker = threading.Thread(target=write, daemon=True)
    worker.start()
    worker.join(timeout=60)
    assert not worker.is_alive(), "the video writer hung after failed renders"
    assert done == [3]


def test_video_colours_survive_encoding(tmp_path):
    colors = [(200, 30, 30), (30, 160, 60), (40, 60, 220), (250, 250, 250)]
    with VideoWriter(tmp_path / "flat.mp4", fps=5) as video:
        for color in colors:
            video.append(np.full((64, 96, 3), color, dtype=np.uint8))
    reader = imageio.get_reader(video.path)
    decoded = [f for f in reader]
    reader.close()
    for frame, color in zip(decoded, colors):
        assert np.abs(frame[16:48, 24:72].reshape(-1, 3).mean(axis=0) - color).max() < 6


def test_odd_frame_sizes_are_padded_to_even(tmp_path):
    with VideoWriter(tmp_path / "odd.mp4", fps=5) as video:
        for _ in range(3):
            video.append(np.full((31, 45, 3), 128, dtype=np.uint8))
    reader = imageio.get_reader(video.path)
    assert reader.get_data(0).shape == (32, 46, 3)
    reader.close()


def test_gif_fallback_when_forced_and_when_ffmpeg_fails(tmp_path):
    frames = [renderer().render(s) for s in moving_snapshots(4)]
    with VideoWriter(tmp_path / "forced.mp4", codec="gif") as video:
        for frame in frames:
            video.append(frame)
    assert video.path == tmp_path / "forced.gif" and video.is_gif
    assert len(imageio.mimread(video.path)) == 4
    with pytest.warns(UserWarning, match="GIF"):
        with VideoWriter(tmp_path / "broken.mp4", codec="no_such_codec") as broken:
            for frame in frames:
                broken.append(frame)
    assert broken.path.suffix == ".gif" and broken.fallback_reason
    assert len(imageio.mimread(broken.path)) == 4
    assert (tmp_path / "broken_poster.png").exists()
    assert not (tmp_path / "broken.mp4").exists()


# ---------------------------------------------------------------- comparison
def test_grid_has_one_labelled_panel_per_variant():
    frames = [np.full((90, 160, 3), 200, dtype=np.uint8) for _ in range(3)]
    labels = ["wheel.diameter = 40 mm", "wheel.diameter = 50 mm", "wheel.diameter = 60 mm"]
    metrics = [{"released": str(10 * i), "singulation": f"{0.9 + 0.01 * i:.2f}"} for i in range(3)]
    grid = compose_grid(frames, labels, metrics)  # 3 variants -> 2 columns, 2 rows
    assert grid.shape[0] % 2 == 0 and grid.shape[1] % 2 == 0
    assert grid.shape[1] >= 2 * 160 and grid.shape[1] < 3 * 160
    panels = np.argwhere(np.all(grid == 200, axis=2))
    assert len(panels) >= 3 * 90 * 160 * 0.95
    # a dark label bar just above each panel, with light text on it
    inside = np.all(grid == 200, axis=2)
    for i in range(3):
        column = 6 + (i % 2) * (160 + 6) + 80  # the middle of panel i
        tops = [r for r in range(1, grid.shape[0]) if inside[r, column] and not inside[r - 1, column]]
        top = tops[i // 2]
        bar = grid[top - 10 : top, column - 80 : column + 80].astype(int)
        assert np.abs(bar - 255).sum(axis=2).mean() > 200  # not the white grid background
        assert (bar.max(axis=2) > 200).any()  # the label's text
    one_row = compose_grid(frames, labels, metrics, columns=3)
    assert one_row.shape[1] >= 3 * 160 and one_row.shape[0] < grid.shape[0]
    with pytest.raises(UserError, match="labels"):
        compose_grid(frames, labels[:2], metrics)


def test_comparison_video_holds_finished_variants(tmp_path):
    short = moving_snapshots(3)
    long = moving_snapshots(5)
    shared = renderer(resolution=(160, 120))
    with ComparisonVideo(tmp_path / "compare.mp4", 2, labels=["a = 1", "a = 2"], renderer=shared, fps=5) as video:
        held = None
        for i in range(5):
            grid = video.append([short[i] if i < 3 else None, long[i]])
            if i == 2:
                held = grid.copy()
    assert not np.array_equal(held, grid)
    width = held.shape[1] // 2
    assert np.array_equal(held[:, :width], grid[:, :width])  # the finished variant keeps its last frame
    reader = imageio.get_reader(tmp_path / "compare.mp4")
    assert len([f for f in reader]) == 5
    reader.close()
    final = imageio.imread(video.final_png)
    assert final.shape == grid.shape


# ---------------------------------------------------------------- metering indices in overlays and panels
def _stalled_indices(t: float):
    from workbench.analysis import RunningIndices

    releases = 1.0 + 0.125 * np.arange(73)
    releases = releases[(releases < 4.2) | (releases > 8.1)]
    return RunningIndices(releases, 1.0, 0.125, transient=1.0).at(t)


def test_index_overlay_shows_speed_both_definitions_counts_and_the_stall():
    from workbench.render.overlay import index_overlay

    assert index_overlay(None, 40.0, 1.0) == {"speed": "40 rpm", "indices": "counted from t = 1 s"}
    before = index_overlay(_stalled_indices(3.0), 40.0)
    assert before["ISO 7256-1 A/D/M"] == "100.0 / 0.0 / 0.0 %" and "STALL" not in before
    during = index_overlay(_stalled_indices(6.0), 40.0)
    assert during["ISO 7256-1 A/D/M"] == "100.0 / 0.0 / 0.0 %"  # the spacings alone still look perfect
    assert during["STALL"].startswith("no release for 1.88 s (since 4.12 s)")
    final = index_overlay(_stalled_indices(10.125), 40.0)
    assert final["GB/T 6973 A/D/M"] == "57.5 / 0.0 / 42.5 %" and final["spacings N / N'"] == "41 / 73"
    assert final["STALL"] == "4.00 s at 4.12 s"


def test_stall_alert_is_drawn_in_red_under_the_metrics():
    from workbench.render.overlay import ALERT

    frame = renderer(title="meter")
    calm = frame.render(disks_snapshot(np.zeros((0, 2)), MM, time=1.0, metrics={"speed": "40 rpm"}))
    alerted = frame.render(disks_snapshot(np.zeros((0, 2)), MM, time=1.0,
                                          metrics={"speed": "40 rpm", "STALL": "4.00 s at 4.12 s"}))
    def reds(image):
        return int(np.sum(np.all(np.abs(image[:, :, :3].astype(int) - ALERT) < 40, axis=2)))
    assert reds(calm) == 0 and reds(alerted) > 50


def test_grid_keeps_its_size_as_metrics_change_and_draws_the_alert_line():
    from workbench.render.overlay import ALERT

    frames = [np.full((90, 160, 3), 200, dtype=np.uint8) for _ in range(2)]
    few = [{"speed": "40 rpm"}, {"speed": "20 rpm"}]
    many = [{"speed": "40 rpm", "ISO": "1", "GB/T": "2", "N": "3", "empty": "4", "STALL": "4.00 s at 4.12 s"},
            {"speed": "20 rpm", "ISO": "1", "GB/T": "2", "N": "3", "empty": "4", "more": "5", "and more": "6"}]
    small, big = compose_grid(frames, ["a", "b"], few, metric_rows=3), compose_grid(frames, ["a", "b"], many,
                                                                                    metric_rows=3)
    assert small.shape == big.shape
    red = np.all(np.abs(big.astype(int) - ALERT) < 40, axis=2)
    assert red[:, : big.shape[1] // 2].sum() > 30 and red[:, big.shape[1] // 2 :].sum() == 0
    with pytest.raises(UserError, match="metric_rows"):
        compose_grid(frames, ["a", "b"], few, metric_rows=1)


def test_compare_panels_show_running_indices_and_final_values_only_at_the_end():
    from workbench.compare import _panel_metrics

    final = {"mean_torque": 0.0123, "simulated_time": 10.0, "qualified_index": 97.6}
    running = {"released": "12", "speed": "40 rpm", "STALL": "1.00 s at 4.12 s", "ISO 7256-1 A/D/M": "1 / 2 / 3 %"}
    early = _panel_metrics(final, running, 5.0)
    assert "mean torque" not in early and "released" not in early
    assert early["ISO 7256-1 A/D/M"] == "1 / 2 / 3 %" and list(early)[-1] == "STALL"
    last = _panel_metrics(final, running, 10.0)
    assert last["mean torque"] == "0.0123 N m" and list(last)[-1] == "STALL"
