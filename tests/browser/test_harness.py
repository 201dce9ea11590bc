"""The browser harness on notebooks written here, not the course's: a panel, a stuck cell.

The panel notebook is built like the course's panels (see lesson/course/widgets.py:
sliders with a description, an Output with an inline matplotlib figure, an
HTML readout with class `lesson-readout`) around `lesson.course.widgets.plane_readout`,
so the harness is proven on a known panel whatever the course notebooks hold.
The stuck notebook shows that the Voila app gives up on a cell after the
timeout set in voila.json instead of leaving a student waiting forever.
"""

import json
import time

import pytest
from _harness import VOILA_TIMEOUT, Slider, open_lab, open_voila, run_panel

PANEL_CODE = [
    """import html
import ipywidgets as widgets
import matplotlib.pyplot as plt
from IPython.display import display
from lesson.course.widgets import plane_rays, plane_readout""",
    """sliders = {
    "p0_z": widgets.FloatSlider(description="p0 z", value=2.0, min=0.5, max=4.0, step=0.1),
    "angle": widgets.FloatSlider(description="angle", value=45.0, min=-80.0, max=80.0, step=1.0),
}
readout = widgets.HTML()
readout.add_class("lesson-readout")
picture = widgets.Output()


def redraw(_=None):
    values = {k: s.value for k, s in sliders.items()}
    readout.value = '<pre class="lesson-readout-text">' + html.escape(plane_readout(tilt=0.0, **values)) + "</pre>"
    p0, v0, n = plane_rays(tilt=0.0, **values)
    with picture:
        picture.clear_output(wait=True)
        fig, ax = plt.subplots(figsize=(4, 3))
        t = -p0[2] / v0[2]
        ax.plot([p0[0], p0[0] + t * v0[0]], [p0[2], p0[2] + t * v0[2]], "o-")
        ax.axhline(0, color="k")
        ax.set_xlim(-1, 25)
        ax.set_ylim(-0.5, 4.5)
        plt.show()


for s in sliders.values():
    s.observe(redraw, "value")
redraw()
display(widgets.VBox([*sliders.values(), picture, readout]))""",
]

SLIDERS = [
    Slider("p0 z", "p0_z", 2.0, 0.5, 4.0, 0.1),
    Slider("angle", "angle", 45.0, -80.0, 80.0, 1.0),
]


def _readout(**values):
    from lesson.course.widgets import plane_readout

    return plane_readout(tilt=0.0, **values)


@pytest.fixture(scope="module")
def generated(build):
    import nbformat

    folder = build / "work" / "generated"
    folder.mkdir(exist_ok=True)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(code) for code in PANEL_CODE]
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, folder / "panel.ipynb")
    timeout = VOILA_TIMEOUT
    stuck = nbformat.v4.new_notebook()
    stuck.cells = [
        nbformat.v4.new_code_cell("print('before')"),
        nbformat.v4.new_code_cell(f"import time\ntime.sleep({timeout + 30})"),
        nbformat.v4.new_code_cell("print('after')"),
    ]
    stuck.metadata["kernelspec"] = nb.metadata["kernelspec"]
    nbformat.write(stuck, folder / "stuck.ipynb")
    return "generated", timeout


def test_harness_lab(page, lab, lab_shutdown, generated, shot):
    panel = open_lab(page, lab, f"{generated[0]}/panel.ipynb")
    run_panel(panel, SLIDERS, _readout, ("angle", "ArrowRight", 3), ("p0 z", 0.8), shot)


def test_harness_voila(page, voila, voila_kernels, generated, shot):
    panel, stalls = open_voila(page, voila, f"{generated[0]}/panel.ipynb", voila_kernels)
    run_panel(panel, SLIDERS, _readout, ("angle", "ArrowLeft", 2), ("p0 z", 0.25), shot)


def test_voila_gives_up_on_a_stuck_cell(page, voila, voila_kernels, generated, shot):
    """A cell that never ends is stopped after voila.json's timeout and the page says so."""
    folder, timeout = generated
    start = time.monotonic()
    page.goto(voila.url(f"voila/render/{folder}/stuck.ipynb"), wait_until="commit")
    page.locator("#jupyter-config-data").wait_for(state="attached")
    voila_kernels.append(
        json.loads(page.locator("#jupyter-config-data").text_content())["kernelId"]
    )
    message = page.get_by_text("was stopped. Reload the page")
    message.wait_for(timeout=(timeout + 15) * 1000)
    took = time.monotonic() - start
    shot("timed-out")
    assert timeout <= took <= timeout + 15, f"the stuck cell was stopped after {took:.1f} s"
    body = page.locator("body").inner_text()
    assert "before" in body and "after" not in body
