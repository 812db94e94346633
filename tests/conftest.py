import os

# Offscreen MuJoCo rendering through EGL (Mesa llvmpipe on a machine without a GPU).
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

# The command line's output is checked as it reads in a pipe or a log at 80 columns, whatever started the
# tests: a terminal (`pytest -s`), an exported COLUMNS or a FORCE_COLOR (which some CI runners set) would
# change what rich prints, in this process and in the command lines the tests start.
os.environ["COLUMNS"] = "80"
for name in ("LINES", "FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE"):
    os.environ.pop(name, None)
