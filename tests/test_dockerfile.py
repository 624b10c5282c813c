"""What can be checked of the image without a Docker daemon (none exists on our machines).

- its base image is the ROS distribution of the pinned wheels;
- every apt ROS package it installs is the twin of a pinned wheel, except the documented
  image-only tools (ros2 CLI, launch, rosbag2), and every pinned ROS wheel the nodes import is
  installed from apt;
- its pip packages are requirements.txt's versions, and every third-party module the package
  imports is installed;
- no setting in the Dockerfile, the entrypoint, compose.yaml or the README's commands hides the
  ROS graph from other containers and hosts (issue 17: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST);
- every executable the README's Docker commands, the Dockerfile and compose.yaml run exists in the
  image as built (console script, launch file, ros2 verb), and the README's two `docker run`
  lines are compose.yaml's two services.
"""

from __future__ import annotations

import ast
import importlib.metadata
import pathlib
import re
import shlex
import sys

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "Dockerfile").read_text()
ENTRYPOINT = (ROOT / "docker/entrypoint.sh").read_text()
COMPOSE = yaml.safe_load((ROOT / "compose.yaml").read_text())
README = (ROOT / "README.md").read_text()

# rclpy's major version per ROS 2 distribution (the wheels carry no distro name).
RCLPY_MAJOR_TO_DISTRO = {3: "humble", 4: "iron", 7: "jazzy", 9: "kilted", 10: "rolling"}

# apt packages with no PyPI wheel here: the reason the image exists.
IMAGE_ONLY = {"ros2run", "ros2launch", "launch-ros", "ros2bag", "rosbag2-storage-mcap", "ros2topic"}

# ROS wheels the project's nodes and message build need at run/build time.
REQUIRED_TWINS = {"rclpy", "std-msgs", "std-srvs", "rmw-fastrtps-cpp", "rosidl-default-generators",
                  "rosidl-default-runtime", "builtin-interfaces", "rosgraph-msgs", "rcl-interfaces",
                  "ament-cmake", "ament-cmake-python", "ament-index-python"}

# `ros2 VERB`: the apt package that installs the verb.
ROS2_VERBS = {"run": "ros2run", "launch": "ros2launch", "bag": "ros2bag", "topic": "ros2topic"}

# Executables of the base image itself that a command may start.
BASE_TOOLS = {"bash", "sh"}

IMAGE = "pitch_sim"


def normalize(name: str) -> str:
    """A distribution name as pip compares it (PEP 503)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def pins() -> dict[str, str]:
    out = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"requirements.txt line {line!r} is not an exact pin"
            out[normalize(name)] = version
    return out


def instructions(text: str) -> list[tuple[str, str]]:
    """The Dockerfile's (INSTRUCTION, arguments) with continuation lines joined, comments dropped."""
    out, current = [], ""
    for line in text.splitlines():
        if line.lstrip().startswith("#") or not line.strip():
            continue
        current += line.rstrip()
        if current.endswith("\\"):
            current = current[:-1] + " "
            continue
        keyword, _, args = current.strip().partition(" ")
        out.append((keyword.upper(), args.strip()))
        current = ""
    return out


def dockerfile_env(text: str) -> dict[str, str]:
    """Every ENV of a Dockerfile: `ENV K=V [K2=V2 ...]` and the legacy `ENV K V`."""
    env = {}
    for keyword, args in instructions(text):
        if keyword != "ENV":
            continue
        words = shlex.split(args)
        if "=" not in words[0]:
            env[words[0]] = " ".join(words[1:])
        else:
            env.update(w.split("=", 1) for w in words)
    return env


def shell_env(text: str) -> dict[str, str]:
    """Variables a shell script sets: `export K=V`, `K=V` and `export K` after an assignment."""
    env = {}
    for line in text.splitlines():
        m = re.match(r"\s*(?:export\s+)?([A-Za-z_][A-Za-z0-9_]*)=(\S*)", line)
        if m:
            env[m.group(1)] = m.group(2).strip("\"'")
    return env


def compose_env(service: dict) -> dict[str, str]:
    env = service.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.split("=", 1) if "=" in e else (e, "") for e in env)
    return {k: str(v) for k, v in env.items()}


def docker_section() -> str:
    m = re.search(r"^## Docker\n(.*?)(?=^## )", README, re.S | re.M)
    assert m, "README.md has no '## Docker' section"
    return m.group(1)


def shell_lines(markdown: str) -> list[str]:
    """The commands of a markdown text's ```bash blocks, continuation lines joined."""
    out = []
    for block in re.findall(r"```bash\n(.*?)```", markdown, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                out.append(words)
    return out


def docker_runs() -> list[tuple[list[str], list[str]]]:
    """Each README `docker run`: (its options, the command after the image name)."""
    runs = []
    for words in shell_lines(docker_section()):
        if words[:2] == ["docker", "run"]:
            assert IMAGE in words, f"docker run without the image {IMAGE!r}: {words}"
            i = words.index(IMAGE)
            runs.append((words[2:i], words[i + 1:]))
    assert runs, "no `docker run` in the README's Docker section"
    return runs


def option_values(options: list[str], *names: str) -> list[str]:
    """The values of `--opt VALUE` / `--opt=VALUE` for any of names."""
    out = []
    for i, opt in enumerate(options):
        for name in names:
            if opt == name and i + 1 < len(options):
                out.append(options[i + 1])
            elif opt.startswith(name + "="):
                out.append(opt[len(name) + 1:])
    return out


# -- what hides the graph ------------------------------------------------------------------------

# Values that keep discovery to this machine or switch it off (ROS 2 Jazzy+ and the older flag).
HIDING = {
    "ROS_AUTOMATIC_DISCOVERY_RANGE": lambda v: v.upper() in {"LOCALHOST", "OFF"},
    "ROS_LOCALHOST_ONLY": lambda v: v == "1",
    # shared memory only: no network transport at all
    "FASTDDS_BUILTIN_TRANSPORTS": lambda v: v.upper() == "SHM",
    # an XML profile can whitelist interfaces; the image must not need one
    "FASTRTPS_DEFAULT_PROFILES_FILE": lambda v: True,
    "FASTDDS_DEFAULT_PROFILES_FILE": lambda v: True,
    "CYCLONEDDS_URI": lambda v: True,
    # a host with default settings is on domain 0; users choose theirs with -e ROS_DOMAIN_ID
    "ROS_DOMAIN_ID": lambda v: v not in {"", "0"},
}


def hiding_settings(env: dict[str, str]) -> list[str]:
    return [f"{k}={v}" for k, v in env.items() if k in HIDING and HIDING[k](v)]


def test_hiding_settings_are_recognized():
    # The checker itself, on each form the files may use.
    assert hiding_settings(dockerfile_env("ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST\n"))
    assert hiding_settings(dockerfile_env("ENV A=1 ROS_LOCALHOST_ONLY=1\n"))
    assert hiding_settings(dockerfile_env("ENV ROS_AUTOMATIC_DISCOVERY_RANGE localhost\n"))
    assert hiding_settings(shell_env("export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST\n"))
    assert hiding_settings(shell_env("  ROS_LOCALHOST_ONLY='1'\n"))
    assert hiding_settings(compose_env({"environment": ["ROS_AUTOMATIC_DISCOVERY_RANGE=OFF"]}))
    assert hiding_settings(compose_env({"environment": {"ROS_DOMAIN_ID": 7}}))
    assert not hiding_settings({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                                "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "ROS_LOCALHOST_ONLY": "0"})


def test_nothing_hides_the_graph_from_other_hosts():
    found = {
        "Dockerfile ENV": hiding_settings(dockerfile_env(DOCKERFILE)),
        "docker/entrypoint.sh": hiding_settings(shell_env(ENTRYPOINT)),
    }
    for name, service in COMPOSE["services"].items():
        found[f"compose.yaml {name}"] = hiding_settings(compose_env(service))
        assert service.get("network_mode") != "none", f"compose.yaml {name}: network_mode none"
    for options, cmd in docker_runs():
        env = dict(e.split("=", 1) for e in option_values(options, "-e", "--env") if "=" in e)
        found[f"README docker run {' '.join(cmd)}"] = hiding_settings(env)
    found = {k: v for k, v in found.items() if v}
    assert not found, f"settings that hide the ROS graph from other containers/hosts: {found}"


def test_compose_puts_both_containers_on_one_bridge_network():
    services = COMPOSE["services"]
    assert len(services) >= 2
    networks = [set(s.get("networks") or ["default"]) for s in services.values()]
    shared = set.intersection(*networks)
    assert shared, f"compose.yaml services share no network: {networks}"
    for net in shared - {"default"}:
        assert (COMPOSE.get("networks") or {}).get(net, {}).get("driver", "bridge") == "bridge"


# -- versions ------------------------------------------------------------------------------------

def apt_ros_packages() -> set[str]:
    return set(re.findall(r"\bros-kilted-([a-z0-9-]+)", DOCKERFILE))


def pip_installs() -> list[list[str]]:
    """The words of every `pip install` in a RUN (up to the end of its command)."""
    out = []
    for keyword, args in instructions(DOCKERFILE):
        for cmd in re.split(r"&&|;", args) if keyword == "RUN" else ():
            words = shlex.split(cmd)
            if "install" in words and any(re.fullmatch(r"pip3?", w) for w in words[:words.index("install")]):
                out.append(words[words.index("install") + 1:])
    return out


def test_base_image_matches_wheel_distribution():
    base = re.search(r"^FROM\s+ros:([a-z]+)", DOCKERFILE, re.M)
    assert base, "Dockerfile must start FROM a ros:<distro> image"
    major = int(pins()["ros-rclpy"].split(".")[0])
    assert RCLPY_MAJOR_TO_DISTRO[major] == base.group(1)
    assert apt_ros_packages(), "no ros-kilted-* apt packages found"
    distros = set(re.findall(r"\bros-([a-z]+)-", DOCKERFILE)) & set(RCLPY_MAJOR_TO_DISTRO.values())
    assert distros == {base.group(1)}, f"apt packages of several distributions: {distros}"


def test_every_apt_ros_package_is_a_pinned_wheel_or_image_only():
    p = pins()
    for pkg in sorted(apt_ros_packages() - IMAGE_ONLY):
        assert f"ros-{pkg}" in p, f"apt ros-kilted-{pkg} has no pinned wheel ros-{pkg} in requirements.txt"
    missing = REQUIRED_TWINS - apt_ros_packages()
    assert not missing, f"pinned wheels with no apt twin in the Dockerfile: {sorted(missing)}"


def test_pip_installs_requirements_versions():
    installs = pip_installs()
    assert installs, "the Dockerfile installs no pip packages"
    copied = {dest: src for keyword, args in instructions(DOCKERFILE) if keyword == "COPY"
              for src, dest in [args.split()[-2:]]}
    p = pins()
    for words in installs:
        constraint = option_values(words, "--constraint", "-c")
        assert constraint and copied.get(constraint[0]) == "requirements.txt", \
            f"pip install {words} must take requirements.txt as its --constraint file"
        assert "--ignore-installed" in words, \
            "pip cannot uninstall apt's numpy (no RECORD file): the install needs --ignore-installed"
        names = [w for w in words if not w.startswith("-") and w not in constraint]
        for spec in names:
            name, _, version = spec.partition("==")
            assert normalize(name) in p, f"pip installs {name}, which requirements.txt does not pin"
            assert version in ("", p[normalize(name)]), \
                f"Dockerfile pins {spec}, requirements.txt {name}=={p[normalize(name)]}"
    # Ubuntu's apt numpy/scipy are older majors: they must not be what the image runs.
    runs = " ".join(args for keyword, args in instructions(DOCKERFILE) if keyword == "RUN")
    assert not re.search(r"\bpython3-(numpy|scipy|matplotlib)\b", runs)


def package_imports() -> set[str]:
    """Top-level third-party modules the package's Python code imports."""
    mods = set()
    for path in (ROOT / "src/pitch_sim_pkg/pitch_sim_pkg").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods.add(node.module.split(".")[0])
    return mods - set(sys.stdlib_module_names) - {"pitch_sim_pkg", "pitch_msgs_pkg"}


def test_every_imported_module_is_installed_in_the_image():
    pip_names = {normalize(w.partition("==")[0]) for words in pip_installs() for w in words}
    apt = {f"ros-{pkg}" for pkg in apt_ros_packages()}
    dists = importlib.metadata.packages_distributions()
    missing = {}
    for mod in sorted(package_imports()):
        names = {normalize(d) for d in dists.get(mod, [])}
        assert names, f"{mod} is imported but not installed here either"
        if not names & (pip_names | apt):
            missing[mod] = sorted(names)
    assert not missing, f"imported by pitch_sim_pkg, installed by neither pip nor apt in the image: {missing}"


# -- what runs in the image ----------------------------------------------------------------------

def console_scripts() -> set[str]:
    tree = ast.parse((ROOT / "src/pitch_sim_pkg/setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "CONSOLE_SCRIPTS" for t in node.targets):
            return {ast.literal_eval(e).split("=")[0].strip() for e in node.value.elts}
    raise AssertionError("CONSOLE_SCRIPTS not found in setup.py")


def missing_executable(cmd: list[str]) -> str | None:
    """Why `cmd` would not start in the image (None: it would). `bash -c` scripts are checked
    command by command."""
    exe, args = cmd[0], cmd[1:]
    if exe in BASE_TOOLS and args[:1] == ["-c"]:
        for part in re.split(r"&&|\|\||;", args[1]):
            why = missing_executable(shlex.split(part))
            if why:
                return why
        return None
    if exe == "ros2":
        verb = args[0] if args else ""
        if ROS2_VERBS.get(verb) not in apt_ros_packages():
            return f"`ros2 {verb}`: its apt package is not installed"
        if verb == "run" and args[1:2] == ["pitch_sim_pkg"] and args[2] not in console_scripts():
            return f"`ros2 run pitch_sim_pkg {args[2]}`: no such console script in setup.py"
        if verb == "launch" and args[1:2] == ["pitch_sim_pkg"] and \
                not (ROOT / "src/pitch_sim_pkg/launch" / args[2]).is_file():
            return f"`ros2 launch pitch_sim_pkg {args[2]}`: no such launch file"
        return None
    # The entrypoint puts the package's console scripts on PATH (like setup.sh).
    if exe in console_scripts() and "/ros2_ws/install/pitch_sim_pkg/lib/pitch_sim_pkg" in ENTRYPOINT:
        return None
    return None if exe in BASE_TOOLS else f"`{exe}`: not installed in the image"


def test_missing_executables_are_found():
    # The checker can fail: each of these would not start.
    for cmd in (["ros2", "run", "pitch_sim_pkg", "no_such_node"], ["ros2", "doctor"],
                ["ros2", "launch", "pitch_sim_pkg", "nope.launch.py"], ["pitch-nothing"],
                ["bash", "-c", "ros2 topic list && no-such-tool --x"]):
        assert missing_executable(cmd), cmd


def test_every_command_run_in_the_image_exists():
    cmds = [cmd for _, cmd in docker_runs()]
    cmds += [s["command"] for s in COMPOSE["services"].values() if "command" in s]
    for keyword, args in instructions(DOCKERFILE):
        if keyword == "CMD":
            cmds.append(ast.literal_eval(args))
    assert ["ros2", "run", "pitch_sim_pkg", "vehicle_node"] in cmds
    problems = [why for why in map(missing_executable, cmds) if why]
    assert not problems, problems
    entry = ROOT / "docker/entrypoint.sh"
    assert entry.stat().st_mode & 0o111, "docker/entrypoint.sh must be executable"
    assert "/ros2_ws/install/setup.bash" in ENTRYPOINT and 'exec "$@"' in ENTRYPOINT


def test_readme_docker_runs_are_the_compose_services():
    # The README's by-hand twins of the compose services: the runs on a named network.
    runs = [(options, cmd) for options, cmd in docker_runs()
            if option_values(options, "--network") not in ([], ["host"])]
    networks = set()
    for name, service in COMPOSE["services"].items():
        twins = [options for options, cmd in runs if cmd == service["command"]]
        assert len(twins) == 1, f"README: not one `docker run --network NET` of compose service {name}"
        options = twins[0]
        networks |= set(option_values(options, "--network"))
        assert set(option_values(options, "--cap-add")) == set(service.get("cap_add", [])), name
        ulimits = {f"{k}={v}" for k, v in (service.get("ulimits") or {}).items()}
        assert set(option_values(options, "--ulimit")) == ulimits, name
        volumes = {v.replace("./", "$PWD/", 1) for v in service.get("volumes", [])}
        assert set(option_values(options, "-v", "--volume")) == volumes, name
    assert len(networks) == 1, f"the README's two containers must share one network, not {networks}"


def test_compose_runs_the_simulator_with_realtime_privileges_and_a_listener():
    services = COMPOSE["services"].values()
    assert ["ros2", "topic", "hz", "/sprung/pitch"] in [s["command"] for s in services]
    sim = [s for s in services if "vehicle_node" in s["command"]]
    assert len(sim) == 1, "compose.yaml: one service runs vehicle_node"
    assert "SYS_NICE" in sim[0].get("cap_add", []) and sim[0]["ulimits"]["rtprio"] == 99
    assert "./bags:/ros2_ws/bags" in sim[0]["volumes"]


def test_dockerignore_keeps_local_artifacts_out():
    ignored = (ROOT / ".dockerignore").read_text().split()
    for path in (".venv", "ros2_ws/build", "ros2_ws/install", ".git"):
        assert path in ignored


def test_image_serves_the_live_view():
    """pitch-foxglove's package is installed (pinned as in requirements.txt, checked above) and
    its default port is exposed."""
    assert re.search(r"\bfoxglove-sdk==", DOCKERFILE)
    assert re.search(r"^EXPOSE\s+8765\b", DOCKERFILE, re.M)
    assert "foxglove:=true" in (ROOT / "README.md").read_text()
