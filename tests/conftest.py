import os

# Offscreen MuJoCo rendering through EGL (Mesa llvmpipe on a machine without a GPU).
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
