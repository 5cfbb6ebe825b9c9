"""Renderer benchmark: 20k disks at 1280x720, render alone and render + H.264 encode.

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_render [--frames 240] [--disks 20000]

Prints frames per second for: render alone; the encoder alone (the peer: ffmpeg/libx264 fed frames already
in yuv420p); pre-rendered RGB frames into a video (conversion + encoding); and render + encode the way
``workbench run`` writes its video. Writes bench/results/NAME.md and .json.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402

from workbench.geometry.primitives import Arc, Body, Motion, Segment  # noqa: E402
from workbench.render import FrameRenderer, VideoWriter  # noqa: E402
from workbench.snapshot import disks_snapshot  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def seed_meter_bodies() -> list[Body]:
    hopper = Body("hopper", [
        Segment((-0.16, 0.09), (-0.16, -0.02)), Segment((-0.16, -0.02), (-0.06, -0.06)),
        Segment((0.16, 0.09), (0.16, -0.02)), Segment((0.16, -0.02), (0.06, -0.06)),
    ])
    cells = [Arc((0.05 * math.cos(a), 0.05 * math.sin(a)), 0.006, a + math.pi / 2, math.pi) for a in
             np.linspace(0, 2 * math.pi, 13)[:-1]]
    wheel = Body("wheel", [Arc((0.0, -0.09), 0.05, 0.0, 2 * math.pi)] + [
        Arc((c.center[0], c.center[1] - 0.09), c.radius, c.start, c.sweep) for c in cells
    ], Motion(center=(0.0, -0.09), omega=3.0))
    return [hopper, wheel]


def snapshots(count: int, disks: int, bodies: list[Body]):
    rng = np.random.default_rng(0)
    base = rng.uniform((-0.155, -0.03), (0.155, 0.085), (disks, 2))
    radius = rng.uniform(0.0009, 0.0012, disks)
    velocity = rng.normal(0.0, 0.3, (disks, 2))
    material = rng.integers(0, 3, disks)
    for i in range(count):
        position = base + 0.0005 * np.column_stack([np.sin(0.3 * i + base[:, 1] * 90),
                                                    np.cos(0.2 * i + base[:, 0] * 70)])
        yield disks_snapshot(position, radius, velocity=velocity, material=material, bodies=bodies,
                             time=i / 30, step=i, metrics={"released": str(i), "torque": "0.12 N m"})


def encode_only(frames: list[np.ndarray], path: Path) -> float:
    """The pure encoder: ffmpeg/libx264 with our options, fed frames already in yuv420p; frames per second."""
    import imageio_ffmpeg

    from workbench.render import raster
    from workbench.render.video import H264_OPTIONS

    height, width = frames[0].shape[:2]
    yuv = []
    for frame in frames:
        out = np.empty(width * height * 3 // 2, dtype=np.uint8)
        raster.rgb_to_yuv420(frame.reshape(-1), width, height, raster.lanes(), out)
        yuv.append(out)
    start = time.perf_counter()
    sink = imageio_ffmpeg.write_frames(str(path), (width, height), fps=30, codec="libx264", quality=None,
                                       pix_fmt_in="yuv420p", pix_fmt_out="yuv420p", macro_block_size=1,
                                       ffmpeg_log_level="error", output_params=H264_OPTIONS)
    sink.send(None)
    for out in yuv:
        sink.send(out)
    sink.close()
    return len(frames) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=240)
    parser.add_argument("--disks", type=int, default=20000)
    parser.add_argument("--supersample", type=int, default=1, help="1: analytic edges (default); 2-8: samples")
    parser.add_argument("--name", default="render", help="results file name (bench/results/NAME.md/json)")
    args = parser.parse_args()
    bodies = seed_meter_bodies()
    scenes = list(snapshots(16, args.disks, bodies))  # cycled, so host-side scene building is not timed
    renderer = FrameRenderer((1280, 720), color_by="speed", supersample=args.supersample, title="bench: seed meter")
    renderer.render(scenes[0])  # compile (offline cache) and fix the view

    start = time.perf_counter()
    frames = [renderer.render(scenes[i % len(scenes)]) for i in range(args.frames)]
    render_fps = args.frames / (time.perf_counter() - start)

    with tempfile.TemporaryDirectory() as folder:
        ffmpeg_fps = encode_only(frames, Path(folder) / "ffmpeg.mp4")
        start = time.perf_counter()
        with VideoWriter(Path(folder) / "encode.mp4", fps=30) as video:
            for frame in frames:
                video.append(frame)
        encode_fps = args.frames / (time.perf_counter() - start)
        del frames

        start = time.perf_counter()
        with VideoWriter(Path(folder) / "render.mp4", fps=30) as video:
            for i in range(args.frames):
                video.append_snapshot(renderer, scenes[i % len(scenes)])
        both_fps = args.frames / (time.perf_counter() - start)
        size_mb = video.path.stat().st_size / 1e6

    rows = [
        ("render alone", render_fps, "FrameRenderer.render, RGB frames"),
        ("encoder alone (peer)", ffmpeg_fps, "ffmpeg/libx264 ultrafast fed pre-converted yuv420p frames"),
        ("RGB frames -> video", encode_fps, "VideoWriter.append of pre-rendered RGB frames (convert + encode)"),
        ("render + encode", both_fps,
         f"VideoWriter.append_snapshot: what `workbench run` does; video {size_mb:.1f} MB"),
    ]
    print(f"disks={args.disks} resolution=1280x720 supersample={args.supersample} frames={args.frames} "
          f"cpus={os.cpu_count()}")
    for label, fps, what in rows:
        print(f"{label:22s}: {fps:7.1f} fps   ({what})")
    print(f"render + encode = {both_fps / ffmpeg_fps:.2f} x the encoder alone; target 100 fps")
    table = ["| | fps | what |", "|---|---|---|"] + [f"| {label} | {fps:.1f} | {what} |" for label, fps, what in rows]
    title = (f"# Renderer: {args.disks} disks at 1280x720, supersample {args.supersample}, {args.frames} frames, "
             f"{os.cpu_count()} CPUs\n\n")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{args.name}.md").write_text(title + "\n".join(table) + "\n\nTarget: render + encode >= 100 fps.\n")
    (RESULTS / f"{args.name}.json").write_text(json.dumps({
        "disks": args.disks, "resolution": [1280, 720], "supersample": args.supersample, "frames": args.frames,
        "cpus": os.cpu_count(), "fps": {label: round(fps, 2) for label, fps, _ in rows}, "target_fps": 100,
    }, indent=2) + "\n")


if __name__ == "__main__":
    main()
