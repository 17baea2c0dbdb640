"""The four ament_python packages: their layout, the colcon build, the ament index, the rule
that every core is pure (no rclpy), and the rule that los_observer's roles import downward only."""

import ast
import configparser
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package
from support import find_executable

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["los_interfaces_py", "los_target_sim", "los_robot_sim", "los_observer"]
EXECUTABLES = {
    "los_interfaces_py": ["recorder", "player", "los_bag"],
    "los_observer": ["los_offline_sim", "observer", "los_graph", "los_bag_report"],
    "los_target_sim": ["sim_clock", "target_sim", "range_sensor"],
    "los_robot_sim": ["command_link", "robot_sim"],
}


@pytest.mark.parametrize("name", PACKAGES)
def test_package_is_a_proper_ament_python_package(name):
    folder = ROOT / name
    package = parse_package(folder / "package.xml")
    assert package.name == name
    assert package.package_format == 3
    assert package.get_build_type() == "ament_python"
    assert (folder / "resource" / name).is_file()
    assert (folder / name / "__init__.py").is_file()
    assert (folder / "setup.py").is_file()
    cfg = configparser.ConfigParser()
    cfg.read(folder / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{name}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{name}"


def test_installed_packages_are_in_the_ament_index(monkeypatch):
    """`make install` is a regular install: the index markers land under the venv's share/."""
    from ament_index_python.packages import get_package_share_directory, get_packages_with_prefixes

    monkeypatch.setenv("AMENT_PREFIX_PATH", os.environ.get("AMENT_PREFIX_PATH", sys.prefix))
    found = get_packages_with_prefixes()
    for name in PACKAGES:
        assert name in found, (
            f"{name} missing from the ament index under {os.environ['AMENT_PREFIX_PATH']}"
        )
    share = Path(get_package_share_directory("los_interfaces_py"))
    assert (share / "package.xml").is_file()
    assert len(list((share / "scenarios").glob("paper_*.yaml"))) == 7
    hard = sorted(p.stem for p in (share / "scenarios").glob("hard_*.yaml"))
    assert hard == ["hard_long_delay", "hard_unequal_sensors", "hard_zigzag"]


@pytest.mark.build
def test_colcon_build_gives_ros2_run_layout(tmp_path):
    """Build with colcon into a temporary folder and find each executable as `ros2 run` does:
    the package's prefix from the ament index, then lib/<pkg>/<exe>."""
    colcon = find_executable("colcon")
    assert colcon, "colcon is not installed (requirements.txt)"
    out = subprocess.run(
        [
            colcon,
            "--log-base",
            str(tmp_path / "log"),
            "build",
            "--base-paths",
            *[str(ROOT / p) for p in PACKAGES],
            "--build-base",
            str(tmp_path / "build"),
            "--install-base",
            str(tmp_path / "install"),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    install = tmp_path / "install"
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(str(install / p) for p in PACKAGES)
    env["PYTHONPATH"] = os.pathsep.join(
        str(
            install
            / p
            / "lib"
            / f"python{sys.version_info.major}.{sys.version_info.minor}"
            / "site-packages"
        )
        for p in PACKAGES
    )
    lookup = (
        "import sys; from ament_index_python.packages import get_package_prefix; "
        "print(get_package_prefix(sys.argv[1]))"
    )
    for package, executables in EXECUTABLES.items():
        prefix = subprocess.run(
            [sys.executable, "-c", lookup, package],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        assert Path(prefix) == install / package
        for exe in executables:
            path = Path(prefix) / "lib" / package / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    run = subprocess.run(
        [str(install / "los_observer" / "lib" / "los_observer" / "los_offline_sim"), "--list"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    assert "6.2a" in run.stdout
    # The code runs from the colcon install, not from the source tree or the venv.
    where = subprocess.run(
        [sys.executable, "-c", "import los_observer; print(los_observer.__file__)"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert where.startswith(str(install))
    # Start one node from the colcon install, as `ros2 run los_target_sim target_sim` would, and
    # see it publish.
    config = install / "los_target_sim" / "share" / "los_target_sim" / "config" / "paper_6_2a.yaml"
    assert config.is_file()
    env.update(ROS_DOMAIN_ID="12", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    listen = (
        "import rclpy, sys\n"
        "from nav_msgs.msg import Odometry\n"
        "rclpy.init(domain_id=12)\n"
        "node = rclpy.create_node('listener')\n"
        "got = []\n"
        "node.create_subscription(Odometry, 'target/truth', got.append, 10)\n"
        "import time\n"
        "deadline = time.monotonic() + 30\n"
        "while len(got) < 3 and time.monotonic() < deadline:\n"
        "    rclpy.spin_once(node, timeout_sec=0.1)\n"
        "print(len(got), got[-1].child_frame_id if got else '')\n"
        "rclpy.try_shutdown()\n"
    )
    node = subprocess.Popen(
        [
            str(install / "los_target_sim" / "lib" / "los_target_sim" / "target_sim"),
            "--ros-args",
            "--params-file",
            str(config),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        heard = subprocess.run(
            [sys.executable, "-c", listen], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        node.send_signal(signal.SIGINT)
        node.communicate(timeout=20)
    assert heard.stdout.split() == ["3", "target"], heard.stdout + heard.stderr


PURE = {  # package: the folders (below the package's module) that hold pure code
    "los_interfaces_py": ["lockstep.py", "timebase.py", "family"],
    "los_target_sim": ["core"],
    "los_robot_sim": ["core"],
    "los_observer": [
        "observer/core",
        "simulation",
        "evaluation/estimation.py",
    ],
}


def test_cores_do_not_import_rclpy():
    code = (
        "import sys\n"
        "import los_interfaces_py.scenario, los_interfaces_py.measurement\n"
        "import los_interfaces_py.lockstep, los_interfaces_py.timebase\n"
        "import los_interfaces_py.family\n"
        "import los_target_sim.core, los_robot_sim.core, los_observer.observer.core\n"
        "import los_observer.simulation.offline, los_observer.simulation.batch\n"
        "import los_observer.evaluation.estimation, los_observer.simulation.capture\n"
        "assert 'rclpy' not in sys.modules, 'a core imported rclpy'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT / "tests")
    for package, places in PURE.items():
        for place in places:
            path = ROOT / package / package / place
            for source in [path] if path.suffix == ".py" else path.rglob("*.py"):
                assert not re.search(r"^\s*(import|from)\s+rclpy", source.read_text(), re.M), (
                    f"{source} imports rclpy"
                )


# los_observer's role folders, low -> high, and what each may import of los_observer:
#   observer/core < observer (the node) < simulation < evaluation < benchmarks;
#   reporting (the markdown tables, fmt, the machine header) imports none of the roles and is
#   imported by evaluation, bringup and benchmarks; bringup (los_graph) may import observer,
#   simulation, evaluation and reporting; nothing imports benchmarks but benchmarks.
ROLE_IMPORTS = {
    "observer.core": {"observer.core"},
    "observer": {"observer.core", "observer"},
    "simulation": {"observer.core", "observer", "simulation"},
    "evaluation": {"observer.core", "observer", "simulation", "reporting", "evaluation"},
    "bringup": {"observer.core", "observer", "simulation", "evaluation", "reporting", "bringup"},
    "benchmarks": {
        "observer.core",
        "observer",
        "simulation",
        "evaluation",
        "reporting",
        "bringup",
        "benchmarks",
    },
    "reporting": {"reporting"},
}


def role_of(module: str) -> str | None:
    """The role of a los_observer module ('los_observer.observer.core.ekf' -> 'observer.core');
    None outside los_observer or for the package itself."""
    parts = module.split(".")
    if parts[0] != "los_observer" or len(parts) < 2:
        return None
    if parts[1] == "observer" and len(parts) > 2 and parts[2] == "core":
        return "observer.core"
    return parts[1]


def imported_modules(source: Path, module: str) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in a file, relative ones resolved against
    ``module`` (the file's own dotted name), imports inside functions included."""
    package = module.split(".")[:-1] if source.name != "__init__.py" else module.split(".")
    found = []
    for node in ast.walk(ast.parse(source.read_text(), str(source))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], *base.split(".")])
                base = base.rstrip(".")
            # 'from los_observer import reporting' imports los_observer.reporting
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
    return found


def test_los_observer_roles_import_downward_only():
    """Order, low -> high: observer/core < observer < simulation < evaluation < benchmarks;
    bringup may import observer, simulation, evaluation and reporting; nothing imports
    benchmarks except benchmarks; reporting imports none of them (ROLE_IMPORTS)."""
    package_root = ROOT / "los_observer" / "los_observer"
    wrong, seen = [], set()
    for source in sorted(package_root.rglob("*.py")):
        relative = source.relative_to(package_root.parent).with_suffix("")
        module = ".".join(relative.parts).removesuffix(".__init__")
        role = role_of(module)
        if role is None:
            continue
        assert role in ROLE_IMPORTS, f"{source}: role {role} is not in ROLE_IMPORTS"
        seen.add(role)
        for line, name in imported_modules(source, module):
            target = role_of(name)
            if target is not None and target not in ROLE_IMPORTS[role]:
                wrong.append(f"{source.relative_to(ROOT)}:{line} ({role}) imports {name}")
    assert seen == set(ROLE_IMPORTS), f"roles not found: {set(ROLE_IMPORTS) - seen}"
    assert not wrong, "imports against the layering:\n" + "\n".join(wrong)


def test_the_layering_check_sees_a_wrong_import(tmp_path):
    """The check above reads absolute, relative and in-function imports."""
    source = tmp_path / "batch.py"
    source.write_text(
        "from los_observer.evaluation.cases import run\n"
        "def f():\n    from ..benchmarks import common\n"
        "from . import offline\n"
    )
    names = sorted(name for _, name in imported_modules(source, "los_observer.simulation.batch"))
    assert names == [
        "los_observer.benchmarks.common",
        "los_observer.evaluation.cases.run",
        "los_observer.simulation.offline",
    ]
    assert [role_of(name) for name in names] == ["benchmarks", "evaluation", "simulation"]


def test_ros_2_from_pypi_starts_a_node_on_localhost():
    """The ROS wheels work here: a real rclpy node on Fast DDS, discovery on the local host."""
    code = (
        "import rclpy\n"
        "rclpy.init(domain_id=71)\n"
        "node = rclpy.create_node('workspace_smoke_test')\n"
        "print(node.get_fully_qualified_name(), rclpy.get_rmw_implementation_identifier())\n"
        "node.destroy_node()\n"
        "rclpy.try_shutdown()\n"
    )
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert "/workspace_smoke_test rmw_fastrtps_cpp" in out.stdout
