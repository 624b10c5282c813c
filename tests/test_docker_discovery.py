"""Two hosts on one subnet, modelled by two network namespaces joined by a veth pair (as two
containers on one bridge network are), each with its own /dev/shm: a SprungPitch talker in one
and a listener in the other discover each other over DDS with the image's discovery settings
(the Dockerfile's and the entrypoint's ROS/DDS variables, nothing else), and do not with the old
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (issue 17).

`--network host`, modelled by one namespace whose two processes each have their own /dev/shm (a
container shares the host's network, not its shared memory): Fast DDS's shared-memory transport
then loses the data, and the README's host-network line (FASTDDS_BUILTIN_TRANSPORTS=UDPv4 in the
container) brings it back.

The addresses are a /30 that exists only inside the namespaces this test creates and deletes: no
traffic leaves them. Skipped, with the reason, where namespaces cannot be created.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from procs import RosProcess
from test_dockerfile import DOCKERFILE, ENTRYPOINT, docker_runs, dockerfile_env, option_values, shell_env

pytestmark = pytest.mark.ros

ADDRESSES = ("10.231.47.1", "10.231.47.2")  # one /30, only inside the test's namespaces
PREFIX_LEN = 30
# Every variable that steers ROS 2 / DDS discovery: the test's own (conftest keeps the suite on
# loopback) are dropped, and the image's put in their place.
DISCOVERY_PREFIXES = ("ROS_", "FASTDDS_", "FASTRTPS_", "CYCLONEDDS_", "RMW_")
LISTEN_COUNT = 20
# How long "no data" is watched, from the moment that proves the data would have come by then:
# both nodes up (the LOCALHOST case) or the talker publishing (the shared-memory case). Measured
# on this machine, a matching pair (the image's settings, the README's host-network line) has
# the talker matched and the first message in within 0.2 s of both nodes being up, and Fast DDS
# re-announces every participant every 3 s (leaseDuration_announcementperiod) should the first
# announcements be missed: 4 s is 20 times the first and more than the second.
ABSENCE_S = 4.0


def ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


def must(result: subprocess.CompletedProcess) -> None:
    assert result.returncode == 0, f"{result.args}: {result.stderr.strip()}"


@pytest.fixture
def two_hosts():
    """Two namespaces joined by a veth pair, addressed in one /30; deleted afterwards."""
    if os.geteuid() != 0 or not shutil.which("ip") or not shutil.which("unshare"):
        pytest.skip("network namespaces need root, `ip` and `unshare`")
    tag = str(os.getpid() % 100000)
    names = (f"pitchsim_a{tag}", f"pitchsim_b{tag}")
    devices = (f"psveth_a{tag}", f"psveth_b{tag}")  # <= 15 characters (IFNAMSIZ)
    created = []
    try:
        for name in names:
            result = ip("netns", "add", name)
            if result.returncode != 0:
                pytest.skip(f"`ip netns add` is not permitted here: {result.stderr.strip()}")
            created.append(name)
        must(ip("link", "add", devices[0], "netns", names[0], "type", "veth",
                "peer", "name", devices[1], "netns", names[1]))
        for name, device, address in zip(names, devices, ADDRESSES):
            must(ip("-n", name, "addr", "add", f"{address}/{PREFIX_LEN}", "dev", device))
            must(ip("-n", name, "link", "set", device, "up"))
            must(ip("-n", name, "link", "set", "lo", "up"))
            # No default route in the namespace: send discovery's multicast out of the veth.
            must(ip("-n", name, "route", "add", "224.0.0.0/4", "dev", device))
        yield names
    finally:
        for name in created:  # deleting a namespace deletes its end of the veth pair, and so both
            ip("netns", "del", name)


@pytest.fixture
def one_host():
    """One namespace with only its loopback up: the host's network stack as `--network host`
    shares it, kept off this machine's real interfaces; deleted afterwards."""
    if os.geteuid() != 0 or not shutil.which("ip") or not shutil.which("unshare"):
        pytest.skip("network namespaces need root, `ip` and `unshare`")
    name = f"pitchsim_h{os.getpid() % 100000}"
    result = ip("netns", "add", name)
    if result.returncode != 0:
        pytest.skip(f"`ip netns add` is not permitted here: {result.stderr.strip()}")
    try:
        must(ip("-n", name, "link", "set", "lo", "up"))
        yield name
    finally:
        ip("netns", "del", name)


def image_env(**override: str) -> dict[str, str]:
    """This environment with its discovery variables replaced by the image's."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(DISCOVERY_PREFIXES)}
    image = {**dockerfile_env(DOCKERFILE), **shell_env(ENTRYPOINT)}
    env.update({k: v for k, v in image.items() if k.startswith(DISCOVERY_PREFIXES)})
    env.update(override)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


def in_namespace(name: str, cmd: list[str]) -> list[str]:
    """`cmd` in namespace `name` with a private /dev/shm (a container's own), so Fast DDS's
    shared-memory transport cannot carry what the network does not."""
    return ["ip", "netns", "exec", name, "unshare", "--mount", "--propagation", "private",
            "sh", "-c", 'mount -t tmpfs tmpfs /dev/shm && exec "$@"', "sh", *cmd]


def listener_and_talker(names: tuple[str, str], env: dict[str, str], count: int,
                        talker_env: dict[str, str] | None = None):
    """A listener (exits after `count` messages) in names[0], a talker (until stopped) in names[1]."""
    listener = RosProcess(in_namespace(names[0], ["smoke_listener", "--ros-args", "-p", f"count:={count}"]),
                          env=env)
    talker = RosProcess(in_namespace(names[1], ["smoke_talker", "--ros-args", "-p", "count:=0"]),
                        env=talker_env or env)
    return listener, talker


def both_up(listener: RosProcess, talker: RosProcess) -> None:
    """Both nodes created (their start-up lines): the absence window starts here, not at spawn."""
    listener.wait_for(r"subscribed to /sprung/pitch", timeout_s=30)
    talker.wait_for(r"waiting for a subscriber", timeout_s=30)


def readme_host_network_env() -> dict[str, str]:
    """The -e variables of the README's `docker run --network host` line."""
    lines = [options for options, _ in docker_runs() if option_values(options, "--network") == ["host"]]
    assert len(lines) == 1, "the README should have one `docker run --network host` line"
    return dict(e.split("=", 1) for e in option_values(lines[0], "-e", "--env"))


def test_image_settings_discover_across_hosts(two_hosts):
    env = image_env()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" not in env or env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    listener, talker = listener_and_talker(two_hosts, env, LISTEN_COUNT)
    with listener, talker:
        assert listener.wait(timeout_s=60) == 0, listener.output
        listener.wait_for(rf"received {LISTEN_COUNT} SprungPitch messages", timeout_s=1)
        assert talker.proc.poll() is None, f"the talker should still be publishing:\n{talker.output}"


def test_localhost_discovery_range_hides_the_graph_across_hosts(two_hosts):
    # The setting issue 17 removed: each namespace's loopback is its own, as a container's is.
    # The talker publishes only once a subscriber matched, so none arrives if they never meet.
    listener, talker = listener_and_talker(two_hosts, image_env(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"), 1)
    with listener, talker:
        both_up(listener, talker)
        with pytest.raises(TimeoutError):
            listener.wait_for(r"received 1 SprungPitch messages", timeout_s=ABSENCE_S)
        assert listener.proc.poll() is None and talker.proc.poll() is None, \
            f"both should still be waiting:\n{listener.output}\n{talker.output}"
        assert "subscriber matched" not in talker.output, f"they met:\n{talker.output}"


def test_readme_host_network_line_reaches_the_host(one_host):
    # The vehicle's container publishes, a node on the host (ROS defaults) listens.
    listener, talker = listener_and_talker((one_host, one_host), image_env(), LISTEN_COUNT,
                                           talker_env=image_env(**readme_host_network_env()))
    with listener, talker:
        assert listener.wait(timeout_s=60) == 0, listener.output


def test_host_network_without_the_transport_setting_loses_the_data(one_host):
    # Why the README's line needs it: both sides see one host and pick shared memory, whose
    # segments the other side's /dev/shm does not have: no data arrives.
    listener, talker = listener_and_talker((one_host, one_host), image_env(), 1)
    with listener, talker:
        both_up(listener, talker)
        # discovery works (UDP): the talker matches and publishes; only the data is lost
        talker.wait_for(r"subscriber matched: publishing", timeout_s=30)
        with pytest.raises(TimeoutError):
            listener.wait_for(r"received 1 SprungPitch messages", timeout_s=ABSENCE_S)
