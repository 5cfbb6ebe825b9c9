"""Videos: H.264 MP4 with the ffmpeg of imageio-ffmpeg (GIF through imageio if ffmpeg is unusable), plus a
poster PNG.

The file is written under a temporary name and moved into place on close, so an interrupted run never leaves
a truncated video that looks finished.
"""
from __future__ import annotations

import contextlib
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Iterable

import numpy as np

from workbench.errors import UserError
from workbench.snapshot import Snapshot

# Speed first: ultrafast encodes 720p several times faster than real time; crf 23 keeps flat-coloured DEM
# frames crisp. No "-tune zerolatency": it turns off x264's frame threads, and a file needs no low latency.
# Frames arrive as yuv420p, written by the renderer's resolve
# pass (append_snapshot) or converted by a parallel Taichi kernel (append of RGB frames,
# workbench.render.raster.rgb_to_yuv420), so ffmpeg skips its single-threaded RGB conversion.
H264_OPTIONS = ["-preset", "ultrafast", "-crf", "23", "-movflags", "+faststart"]
# The encoder runs at a lower CPU priority than the renderer that feeds it: on 2 cores the two compete, and a
# descheduled Taichi worker stalls a whole parallel kernel, while the encoder only has to keep up on average
# (the frame queue between them is bounded).
ENCODER_NICENESS = 10


class FFmpegEncoder:
    """ffmpeg (the binary imageio-ffmpeg ships) encoding raw yuv420p frames from its stdin into ``path``.

    Our own small process wrapper rather than ``imageio_ffmpeg.write_frames``, for two things the latter does
    not offer: the encoder's priority (``ENCODER_NICENESS``) and its exit status and last error line."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float, codec: str, options: list[str]):
        import imageio_ffmpeg

        width, height = size
        command = [
            imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "yuv420p",
            "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-", "-an", "-vcodec", codec, "-pix_fmt", "yuv420p",
            *options, str(path),
        ]
        nice = shutil.which("nice") if ENCODER_NICENESS else None
        if nice:
            command = [nice, "-n", str(ENCODER_NICENESS), *command]
        self._log = tempfile.TemporaryFile()
        self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                         stderr=self._log)

    def send(self, frame: np.ndarray) -> None:
        self._process.stdin.write(memoryview(frame))

    def close(self, timeout: float = 300.0) -> None:
        """Flush and wait for ffmpeg; OSError if it failed (with its last error line)."""
        try:
            try:
                self._process.stdin.close()
            except OSError:
                pass  # it already died; its exit status says why
            code = self._process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
            raise OSError(f"ffmpeg did not finish within {timeout:.0f} s and was stopped") from None
        finally:
            self._log.seek(0)
            lines = self._log.read().decode(errors="replace").strip().splitlines()
            self._log.close()
        if code != 0:
            raise OSError(lines[-1] if lines else f"ffmpeg exited with code {code}")


def even_frame(frame: np.ndarray) -> np.ndarray:
    """yuv420p needs even width and height: repeat the last row/column where one is odd."""
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] not in (3, 4) or frame.dtype != np.uint8:
        raise UserError(f"a video frame must be an (H, W, 3) uint8 image, got shape {frame.shape} {frame.dtype}")
    frame = frame[:, :, :3]
    pad_y, pad_x = frame.shape[0] % 2, frame.shape[1] % 2
    if pad_y or pad_x:
        frame = np.pad(frame, ((0, pad_y), (0, pad_x), (0, 0)), mode="edge")
    return np.ascontiguousarray(frame)


def probe_encoder(codec: str) -> str | None:
    """Encode one tiny frame with ``codec``; None if that works, else why not (ffmpeg missing, no codec)."""
    try:
        import imageio_ffmpeg

        command = [
            imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", "16x16",
            "-i", "-", "-frames:v", "1", "-vcodec", codec, "-pix_fmt", "yuv420p", "-f", "null", "-",
        ]
        done = subprocess.run(command, input=bytes(16 * 16 * 3), capture_output=True, timeout=30)
    except (ImportError, RuntimeError, OSError, subprocess.TimeoutExpired) as error:
        return f"{type(error).__name__}: {error}"
    if done.returncode != 0:
        lines = done.stderr.decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else f"ffmpeg exited with code {done.returncode}"
    return None


class _PipeWriter:
    """Feeds ffmpeg's stdin from a thread, so rendering the next frame overlaps writing this one.

    Without it the renderer stalls on every frame: the pipe holds 64 KiB and a 720p yuv420p frame is 1.4 MB,
    so the write returns only once ffmpeg has read the whole frame. Frames travel in a small ring of
    buffers (``DEPTH`` in flight); ``buffer()`` blocks while all are in flight, so memory stays bounded.
    The thread only writes bytes (the GIL is released in the write), so no Taichi call leaves the main thread.
    """

    DEPTH = 3

    def __init__(self, sink, frame_bytes: int):
        self._sink = sink  # an FFmpegEncoder
        self._free: queue.Queue = queue.Queue()
        for _ in range(self.DEPTH):
            self._free.put(np.empty(frame_bytes, dtype=np.uint8))
        self._full: queue.Queue = queue.Queue()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="video-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._full.get()
            if item is None:
                return
            if self.error is None:
                try:
                    self._sink.send(item)
                except BaseException as error:  # reported on the main thread by the next call
                    self.error = error
            self._free.put(item)

    def buffer(self) -> np.ndarray:
        """A free frame buffer (waits while ``DEPTH`` frames are in flight)."""
        self.raise_error()
        return self._free.get()

    def submit(self, frame: np.ndarray) -> None:
        self._full.put(frame)

    def release(self, frame: np.ndarray) -> None:
        """Return an unused buffer (the render that was to fill it failed)."""
        self._free.put(frame)

    def raise_error(self) -> None:
        if self.error is not None:
            raise self.error

    def finish(self) -> None:
        """Wait until every submitted frame is written (the sink stays open)."""
        self._full.put(None)
        self._thread.join()
        self.raise_error()


def poster_path(video: Path) -> Path:
    return video.with_name(f"{video.stem}_poster.png")


class VideoWriter:
    """``with VideoWriter("run/video.mp4", fps=30) as video: video.append(frame)``.

    If ffmpeg cannot be started (or ``codec="gif"``), frames go to ``<name>.gif`` instead and a warning says
    why; ``path`` is then the GIF. On close the last frame is saved as ``<name>_poster.png``.
    """

    def __init__(self, path: str | os.PathLike, fps: float = 30, codec: str = "libx264"):
        if fps <= 0:
            raise UserError(f"video fps = {fps}: use a positive frame rate, e.g. 30")
        self.requested = Path(path)
        self.path = self.requested
        self.fps = float(fps)
        self.codec = codec
        self.frame_count = 0
        self.fallback_reason: str | None = None
        self._size: tuple[int, int] | None = None
        self._ffmpeg = None
        self._gif = None
        self._partial: Path | None = None
        self._last: np.ndarray | None = None
        self._pipe: _PipeWriter | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if codec == "gif" or self.path.suffix.lower() == ".gif":
            self._fall_back("GIF requested")

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)

    @property
    def is_gif(self) -> bool:
        return self.fallback_reason is not None

    @property
    def poster(self) -> Path:
        return poster_path(self.path)

    def _fall_back(self, reason: str) -> None:
        self.fallback_reason = reason
        self.path = self.requested.with_suffix(".gif")
        if reason != "GIF requested":
            warnings.warn(f"video: ffmpeg failed ({reason}); writing a GIF instead: {self.path}", stacklevel=3)

    def _start(self, frame: np.ndarray) -> None:
        height, width = frame.shape[:2]
        self._size = (width, height)
        self._partial = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        if not self.is_gif:
            problem = probe_encoder(self.codec)
            if problem:
                self._fall_back(problem)
                self._partial = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
            else:
                self._ffmpeg = FFmpegEncoder(self._partial, (width, height), self.fps, self.codec,
                                             H264_OPTIONS if self.codec == "libx264" else [])
                self._pipe = _PipeWriter(self._ffmpeg, width * height * 3 // 2)
                self._send(frame)
                return
        import imageio.v2 as imageio

        self._gif = imageio.get_writer(str(self._partial), format="GIF", mode="I", duration=1.0 / self.fps, loop=0)
        self._gif.append_data(frame)

    def append(self, frame: np.ndarray) -> None:
        frame = even_frame(frame)
        if self._size is None:
            self._start(frame)
        elif (frame.shape[1], frame.shape[0]) != self._size:
            raise UserError(
                f"video {self.requested}: frame {self.frame_count} is {frame.shape[1]}x{frame.shape[0]} but the "
                f"video is {self._size[0]}x{self._size[1]}; render every frame with the same resolution"
            )
        elif self._ffmpeg is not None:
            self._send(frame)
        else:
            self._gif.append_data(frame)
        self._last = frame
        self.frame_count += 1

    def append_snapshot(self, renderer, snapshot: Snapshot) -> np.ndarray:
        """Render ``snapshot`` with ``renderer`` (a FrameRenderer) and append it; returns the RGB frame.

        Where the renderer can (``renderer.writes_yuv420``), it renders straight into the encoder's input
        buffer, RGB and yuv420p in one pass, so a video costs no separate conversion."""
        if self._pipe is None or not renderer.writes_yuv420:
            frame = renderer.render(snapshot)
            self.append(frame)
            return frame
        width, height = renderer.resolution
        if (width, height) != self._size:
            raise UserError(
                f"video {self.requested}: frame {self.frame_count} is {width}x{height} but the video is "
                f"{self._size[0]}x{self._size[1]}; render every frame with the same resolution"
            )
        frame = self._submit(lambda yuv: renderer.render(snapshot, yuv420=yuv))
        self._last = frame
        self.frame_count += 1
        return frame

    def _send(self, frame: np.ndarray) -> None:
        from workbench.render import raster

        raster.ensure_runtime()
        height, width = frame.shape[:2]
        self._submit(lambda yuv: raster.rgb_to_yuv420(frame.reshape(-1), width, height, raster.lanes(), yuv))

    def _submit(self, fill):
        """Take a free encoder buffer, ``fill`` it, hand it to the writer thread; returns what fill returned.
        A buffer whose fill fails goes back to the pool (else three failures would block the next call)."""
        with self._ffmpeg_errors():
            yuv = self._pipe.buffer()
            try:
                result = fill(yuv)
            except BaseException:
                self._pipe.release(yuv)
                raise
            self._pipe.submit(yuv)
        return result

    @contextlib.contextmanager
    def _ffmpeg_errors(self):
        try:
            yield
        except OSError as error:  # the encoder worked at the start (probed), so this is the disk or ffmpeg dying
            raise UserError(
                f"video {self.requested}: ffmpeg stopped after {self.frame_count} frames "
                f"({str(error).splitlines()[0]}); check free disk space, or write a GIF with codec='gif'"
            ) from error

    def _close_ffmpeg(self) -> None:
        if self._ffmpeg is None:
            return
        encoder, self._ffmpeg = self._ffmpeg, None
        pipe, self._pipe = self._pipe, None
        with self._ffmpeg_errors():
            try:
                if pipe is not None:
                    pipe.finish()
            finally:
                encoder.close()

    def close(self, keep: bool = True) -> Path:
        """Finish the file, move it into place and write the poster; ``keep=False`` discards it.

        If the encoder failed, the partial file is removed and the error raised (unless already discarding)."""
        failure: UserError | None = None
        try:
            self._close_ffmpeg()
        except UserError as error:
            failure, wanted, keep = error, keep, False
        if self._gif is not None:
            self._gif.close()
            self._gif = None
        if self._partial is not None and self._partial.exists():
            if keep and self.frame_count:
                os.replace(self._partial, self.path)
            else:
                self._partial.unlink()
        self._partial = None
        if keep and self._last is not None:
            import imageio.v3 as iio

            iio.imwrite(self.poster, self._last)
        if failure is not None and wanted:
            raise failure
        return self.path


def render_video(snapshots: Iterable[Snapshot], path: str | os.PathLike, renderer, fps: float = 30) -> Path:
    """Render every snapshot with ``renderer`` (a FrameRenderer) into a video; returns the written path."""
    with VideoWriter(path, fps=fps) as video:
        for snapshot in snapshots:
            video.append_snapshot(renderer, snapshot)
    if video.frame_count == 0:
        raise UserError(f"video {path}: there were no snapshots to render; record at least one frame")
    return video.path
