"""drivesim: multi-sensor driving RL on SAPIEN / ManiSkill3 with procedural towns."""
from setuptools import find_packages, setup

setup(
    name="drivesim",
    version="0.1.0",
    description="Multi-sensor (RGB, depth, LiDAR) driving RL environments and fusion policies",
    python_requires=">=3.10",
    packages=find_packages(include=["drivesim*", "scenes*", "policies*", "tools*", "experiments*"]),
    package_data={
        "scenes": ["presets/*.yaml"],
        "tools": ["configs/*.yaml"],
        "experiments": ["grids/*.yaml"],
        "drivesim": ["suites/*.yaml", "dataset/configs/*.yaml", "sensors/shaders/*/*.vert",
                     "sensors/shaders/*/*.frag", "sensors/shaders/*/*.glsl", "sensors/shaders/*/*"],
    },
    # every third-party package drivesim imports, pinned as tools/setup.sh installs them
    # (requirements.txt holds the same list; tests/test_packaging.py keeps them equal)
    install_requires=[
        "torch==2.13.0",
        "mani-skill==3.0.1",
        "sapien==3.0.3",
        "gymnasium==1.1.1",
        "open3d==0.20.0",
        "rsl-rl-lib==5.5.1",
        "opencv-python-headless==4.11.0.86",
        "numpy<2.3",
        "pandas==3.1.2",
        "pyyaml==6.0.5",
        "matplotlib==3.11.2",
        "tensorboard==2.22.0",
        "tensordict==0.15.7",
        "tqdm==4.70.1",
        "imageio==2.38.2",
        "trimesh==5.2.5",
        "h5py==3.16.0",
        "transforms3d==0.4.2",
        "scipy==1.17.1",
    ],
    extras_require={"ray": ["ray==2.60.0"]},
    entry_points={
        "console_scripts": [
            "drivesim-render=tools.render:main",
            "drivesim-bench=tools.bench:main",
            "drivesim-pretrain=tools.pretrain:main",
            "drivesim-train=tools.train:main",
            "drivesim-eval=tools.eval:main",
            "drivesim-experiment=tools.experiment:main",
        ]
    },
)
