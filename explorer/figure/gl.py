"""The one GL context factory: offscreen EGL (Mesa llvmpipe on a CPU machine) or a window's."""
from __future__ import annotations

from kernels.extras import require

from ..model.errors import BackendError

GL_REQUIRE = 330
INSTALL_HINT = ("install an EGL driver and Mesa: `apt-get install libegl1 libgl1-mesa-dri` "
                "(llvmpipe renders on the CPU)")


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _import_moderngl():
    return require("moderngl", "rendering (OpenGL)")


def create_context(window: bool = False):
    """A moderngl context: standalone on EGL, or (window=True) the current glfw window's."""
    moderngl = _import_moderngl()
    try:
        if window:
            return moderngl.create_context(require=GL_REQUIRE)
        return moderngl.create_context(standalone=True, backend="egl", require=GL_REQUIRE)
    except Exception as e:  # noqa: BLE001 - glcontext raises bare Exception for every driver failure
        where = "the window" if window else "EGL"
        raise BackendError(f"no OpenGL {GL_REQUIRE // 100}.{GL_REQUIRE % 100 // 10} context on {where} "
                        f"({_first_line(e)}): {INSTALL_HINT}") from None


def max_samples(ctx) -> int:
    """MSAA samples to use: 4 where the driver offers them (llvmpipe does), else none."""
    return 4 if ctx.max_samples >= 4 else 0
