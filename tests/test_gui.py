"""The interactive window: slider helpers, the method API offscreen, and the real window under Xvfb."""
from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from workbench.config import load_design
from workbench.errors import UserError
from workbench.gui import (ACTIONS, BUTTON_FONT, PANEL_WIDTH, SLIDER_FONT, STATUS_RGB, TEXT_ROOM, WIDGET_HEIGHT,
                           WorkbenchWindow, choice_button_texts, display_unit, fit_widget_text, running_indices,
                           slider_range, slider_text, widget_text_width, wrap_text)

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["granular.count=40", "granular.inlet=null", "part.parameters.hopper_height=60mm"]


@pytest.fixture(scope="module")
def design():
    return load_design(ROOT / "designs" / "cell_wheel_meter.yaml", SMALL)


def test_display_units_and_slider_ranges() -> None:
    assert display_unit("length") == ("mm", 1e-3)
    unit, per = display_unit("angular_speed")
    assert unit == "rpm" and 30 * per == pytest.approx(np.pi)
    assert slider_range("length", 60.0, 20.0, 500.0) == (30.0, 120.0)
    assert slider_range("length", 30.0, 20.0, 500.0) == (20.0, 60.0)  # clipped at the generator's limit
    assert slider_range("count", 12, 1, 200) == (6.0, 24.0)
    assert slider_range("angular_speed", 0.0, 0.0, None) == (0.0, 1.0)


def test_widget_texts_fit_ti_gui_widgets() -> None:
    """ti.GUI clips text at a widget's edge: every shipped generator's sliders and buttons fit unshortened."""
    from workbench.geometry.generators import REGISTRY

    assert widget_text_width("cell_shape: semicircular", BUTTON_FONT) > TEXT_ROOM  # what the old buttons said
    assert all(widget_text_width(text, BUTTON_FONT) <= TEXT_ROOM for text in ACTIONS)
    for generator in REGISTRY.values():
        for p in generator.parameters:
            if not p.gui:
                continue
            if p.kind == "choice":
                texts = choice_button_texts(p.name, p.choices)
                assert all(widget_text_width(t, BUTTON_FONT) <= TEXT_ROOM for t in texts)
                assert all(option in text for option, text in zip(p.choices, texts))
                continue
            unit, per = display_unit(p.kind)
            lo, hi = slider_range(p.kind, float(p.default) / per, None if p.minimum is None else p.minimum / per,
                                  None if p.maximum is None else p.maximum / per)
            label = f"{p.name} [{unit}]" if unit else p.name
            assert slider_text(label, lo, hi) == label, (generator.name, label)
    long = fit_widget_text("a button text that is far too long")
    assert long.endswith("..") and widget_text_width(long, BUTTON_FONT) <= TEXT_ROOM < widget_text_width(
        long[:-2] + "x..", BUTTON_FONT)
    label = slider_text("a_slider_label_that_is_far_too_long [mm]", 0.0, 120.0)
    assert label.endswith("..") and widget_text_width(label + ": 120.000", SLIDER_FONT) <= TEXT_ROOM
    assert wrap_text("one two three", 15, 10_000) == ["one two three"]
    assert all(len(line) >= 1 for line in wrap_text("x" * 200 + " y", 15, 100))


def test_running_indices_count_the_spacings_so_far(design) -> None:
    """A meter that releases once per cell but skips one: 9 qualified spacings and 1 miss so far."""
    from types import SimpleNamespace

    from workbench.scene import part_for_design

    part, _ = part_for_design(design)
    period = 2 * np.pi / abs(part.meter.omega) / part.meter.cell_count  # one cell passes every period
    start = design.analysis.transient + 0.3 * period
    times = np.array([start + k * period for k in range(12) if k != 5])
    sim = SimpleNamespace(info=SimpleNamespace(part=part), design=design, time=float(times[-1]) + 0.5 * period,
                          release_times=lambda: times)
    lines = running_indices(sim)
    assert lines["qualified"] == "90.0 %" and lines["miss"] == "10.0 %" and lines["multiple"] == "0.0 %"
    assert lines["spacings"] == "10"
    assert lines["cells empty"].startswith("1 of ")
    sim.time = design.analysis.transient / 2
    assert list(running_indices(sim)) == ["indices"]  # nothing counted inside the transient


def wheel_region(window: WorkbenchWindow) -> tuple[slice, slice]:
    """Rows and columns of the window around the wheel body (in the window's current view)."""
    from workbench.render.frame import bodies_bounds

    part = window.sim.info.part
    wheel = [b for b in part.bodies if b.name == part.meter.wheel_body]
    xmin, ymin, xmax, ymax = bodies_bounds(wheel)
    c0, r0 = window.renderer.world_to_pixel(xmin, ymax)
    c1, r1 = window.renderer.world_to_pixel(xmax, ymin)
    return slice(int(r0), int(r1) + 1), slice(int(c0), int(c1) + 1)


@pytest.mark.heavy
def test_offscreen_window_applies_geometry_without_recompiling(design, tmp_path: Path) -> None:
    from kernels.engine import compiled_kernel_count

    window = WorkbenchWindow(design, show=False, out=tmp_path)
    try:
        assert set(window.controls) == {"wheel_diameter", "cell_count", "cell_length", "cell_depth", "speed"}
        assert "choice:cell_shape:rectangular" in window.actions
        shown = window.overlay_lines()
        assert shown["wheel speed"] == "30 rpm" and shown["cell_shape"] == "round"
        assert "indices" in shown and float(shown["real-time factor"]) > 0
        before = window.canvas_image()
        assert before.shape == (window.size[1], window.size[0], 3)
        assert np.all(before[:, -PANEL_WIDTH:] == before[0, -1])  # the widget column is left free
        compiled = compiled_kernel_count()
        window.set_parameter("wheel_diameter", 0.075)
        assert window.controls["wheel_diameter"].widget.value == pytest.approx(75.0)
        assert window.apply() and window.design.part.parameters["wheel_diameter"] == pytest.approx(0.075)
        assert window.sim.time == 0.0
        window.step_frame()
        assert window.sim.time == pytest.approx(1 / 30, abs=window.sim.dt)
        assert compiled_kernel_count() == compiled
        assert window.snapshot().stat().st_size > 1000
        assert window.export_dxf().read_text().count("ARC") > 0

        window.set_parameter("cell_shape", "rectangular")
        assert window.apply() and window.design.part.parameters["cell_shape"] == "rectangular"
        assert window.overlay_lines()["cell_shape"] == "rectangular"
        window.set_parameter("cell_length", 0.09)  # 12 cells of 90 mm do not fit on a 75 mm wheel
        assert not window.apply()
        assert "not applied" in window.status and window.design.part.parameters["cell_length"] == 0.011
        assert "cells of 90 mm" in window.status and "cell_wheel_meter.yaml" not in window.status
        # the whole message is drawn, wrapped, over the frame's bottom left (not clipped at the legend)
        width = window.size[0] - PANEL_WIDTH
        rows, cols = slice(window.size[1] // 2, None), slice(0, width // 2 + 12)

        def status_pixels(image):
            return int(np.all(np.abs(image[rows, cols].astype(int) - STATUS_RGB) < 25, axis=2).sum())

        assert status_pixels(window.canvas_image()) > status_pixels(window.frame) + 300
        assert status_pixels(window.canvas_image()[:, width // 2 + 12:]) == 0
        with pytest.raises(UserError, match="main parameter"):
            window.set_parameter("hopper_wall_angle", 0.5)
        window.toggle_pause()
        assert window.paused and window.status == "paused"
    finally:
        window.close()
    with pytest.raises(UserError, match="14 sliders and buttons need 560 pixels"):
        WorkbenchWindow(design, show=False, out=tmp_path, size=(1120, 400))


def _free_display() -> int:
    for number in range(90, 200):
        if not Path(f"/tmp/.X{number}-lock").exists() and not Path(f"/tmp/.X11-unix/X{number}").exists():
            return number
    pytest.skip("no free X display number for Xvfb")


@pytest.fixture
def xvfb(monkeypatch):
    binary = shutil.which("Xvfb")
    if binary is None:
        pytest.skip("Xvfb is not installed (apt-get install -y xvfb)")
    number = _free_display()
    server = subprocess.Popen([binary, f":{number}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10.0
        while not Path(f"/tmp/.X11-unix/X{number}").exists():
            if server.poll() is not None or time.monotonic() > deadline:
                pytest.skip(f"Xvfb did not start on display :{number}")
            time.sleep(0.05)
        monkeypatch.setenv("DISPLAY", f":{number}")
        yield number
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.mark.gui
def test_window_under_xvfb_shows_the_new_wheel(design, xvfb, tmp_path: Path) -> None:
    import imageio.v3 as iio

    from kernels.engine import compiled_kernel_count

    window = WorkbenchWindow(design, show=True, out=tmp_path)
    try:
        first = iio.imread(window.screenshot(tmp_path / "before.png"))[:, :, :3].astype(int)
        assert first.shape == (window.size[1], window.size[0], 3)
        panel = first[:, -PANEL_WIDTH:]
        assert np.abs(panel - panel[-1, -1]).max() > 60  # ti.GUI drew its sliders and buttons there
        # every widget's text ends where the width model puts it, inside the widget (none clipped)
        texts = [slider_text(c.label, c.minimum, c.maximum) + f": {c.widget.value:.3f}"
                 for c in window.controls.values()] + window.button_texts
        for k, text in enumerate(texts):
            size = SLIDER_FONT if k < len(window.controls) else BUTTON_FONT
            block = panel[k * WIDGET_HEIGHT + 1: k * WIDGET_HEIGHT + (22 if size == SLIDER_FONT else 39), 1:-1]
            ink = np.nonzero((block.sum(axis=2) < 300).any(axis=0))[0]
            assert len(ink) and ink.max() < PANEL_WIDTH - 8, (text, ink.max())
            assert abs((ink.max() - ink.min()) - widget_text_width(text, size)) < 8, (text, ink.max() - ink.min())
        compiled = compiled_kernel_count()
        window.set_parameter("wheel_diameter", 0.085)
        assert window.apply()
        window.step_frame()
        second = iio.imread(window.screenshot(tmp_path / "after.png"))[:, :, :3].astype(int)
        rows, cols = wheel_region(window)
        change = np.abs(second[rows, cols] - first[rows, cols]).mean()
        assert change > 8.0, f"the wheel region barely changed (mean |diff| = {change:.2f})"
        assert compiled_kernel_count() == compiled
    finally:
        window.close()
