#!/usr/bin/python3
"""Structural check of docker/Dockerfile and docker/compose.yaml (no Docker engine runs in CI here,
so `docker build` / `docker compose config` cannot prove them). Debian python3 + python3-yaml only.

Checks: the Dockerfile's stages and base image, that the build stage runs exactly the scripts CI
runs, non-root runtime users, the client image without libtorch, every binary copied into an image
being a CMake executable target (and a ninja output when a build dir is given); compose services,
images/build targets, volumes, env, health check, depends_on, profiles; the discovery profiles file
keeping the shipped QoS."""
import argparse
import re
import shlex
import subprocess
import tempfile
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

errors = []


def check(cond, msg):
    if not cond:
        errors.append(msg)
    return cond


def dockerfile_instructions(text):
    """(instruction, args) with line continuations joined and comments dropped."""
    out, cur = [], ""
    for line in text.splitlines():
        s = line.strip()
        if not cur and (not s or s.startswith("#")):
            continue
        cur += " " + s[:-1] if s.endswith("\\") else " " + s
        if not s.endswith("\\"):
            word, _, rest = cur.strip().partition(" ")
            out.append((word.upper(), rest.strip()))
            cur = ""
    return out


def parse_stages(instrs):
    args, stages, cur = {}, {}, None
    for ins, rest in instrs:
        if ins == "ARG" and cur is None:
            k, _, v = rest.partition("=")
            args[k] = v
        elif ins == "FROM":
            m = re.match(r"(\S+)(?:\s+AS\s+(\S+))?", rest, re.I)
            base = re.sub(r"\$\{(\w+)\}", lambda g: args.get(g.group(1), g.group(0)), m.group(1))
            cur = m.group(2) or f"stage{len(stages)}"
            stages[cur] = {"from": base, "instrs": []}
        elif cur is not None:
            stages[cur]["instrs"].append((ins, rest))
    return stages


def cmake_executables(src):
    targets = {}
    for cm in src.rglob("CMakeLists.txt"):
        if any(p.startswith("build") for p in cm.relative_to(src).parts):
            continue
        for name in re.findall(r"add_executable\(\s*([A-Za-z0-9_]+)", cm.read_text()):
            targets[name] = cm.parent.relative_to(src)
    return targets


def check_dockerfile(src, build):
    text = (src / "docker/Dockerfile").read_text()
    stages = parse_stages(dockerfile_instructions(text))
    for name in ("build", "runtime-base", "client", "server", "trainer"):
        check(name in stages, f"Dockerfile: stage '{name}' missing")
    for name, st in stages.items():
        base = st["from"]
        check(base == "debian:12" or base in stages, f"Dockerfile: stage {name} FROM {base}, not debian:12")
    build_runs = " && ".join(r for i, r in stages["build"]["instrs"] if i == "RUN")
    # The same entry points CI uses (scripts/test builds with scripts/build after install-deps).
    check(re.search(r"(^|&&\s*|\s)scripts/install-deps(\s|$)", build_runs), "build stage does not run scripts/install-deps")
    check(re.search(r"scripts/build(\s|$)", build_runs), "build stage does not run scripts/build")
    check("cmake " not in build_runs, "build stage runs cmake itself instead of scripts/build")
    ci = (src / "scripts/test").read_text() if (src / "scripts/test").exists() else ""
    check("scripts/build" in ci or "build" in ci, "scripts/test (CI) does not call scripts/build")

    # Binaries produced in the build stage: cp build/<dir>/<exe> ... /out/bin/
    targets = cmake_executables(src)
    produced = set()
    for path in re.findall(r"\bbuild/([\w/]+/)?(\w+)\b(?=[^/]|$)", build_runs):
        d, exe = path[0].rstrip("/"), path[1]
        if not d:
            continue
        produced.add(exe)
        if check(exe in targets, f"Dockerfile copies build/{d}/{exe}: no add_executable({exe}) in the sources"):
            check(str(targets[exe]) == d, f"build/{d}/{exe}: the target lives in {targets[exe]}/, not {d}/")
        ninja = build / "build.ninja" if build else None
        if ninja and ninja.exists():
            check(re.search(rf"^build {re.escape(d)}/{exe}:", ninja.read_text(), re.M),
                  f"build dir has no ninja output {d}/{exe}")
    for script in re.findall(r"\bscripts/([\w-]+)", build_runs):
        p = src / "scripts" / script
        check(p.is_file(), f"Dockerfile uses scripts/{script}: missing")
        if script != "build":
            produced.add(script)
    hc = src / "scripts/healthcheck"
    check(hc.is_file() and hc.stat().st_mode & 0o111, "scripts/healthcheck missing or not executable")

    for name in ("client", "server", "trainer"):
        instrs = stages[name]["instrs"]
        users = [r for i, r in instrs if i == "USER"]
        check(users and users[-1] not in ("root", "0"), f"stage {name}: no non-root USER")
        runs = " ".join(r for i, r in instrs if i == "RUN")
        for i, r in instrs:
            if i == "COPY" and "--from=build" in r:
                for f in shlex.split(r)[1:-1]:
                    if f.startswith("/out/bin/"):
                        check(Path(f).name in produced, f"stage {name} copies {f}, which the build stage never makes")
        check(any(i == "ENTRYPOINT" for i, _ in instrs), f"stage {name}: no ENTRYPOINT")
        if name == "client":
            check("--runtime-client" in runs, "client stage does not install --runtime-client")
            check("torch" not in runs and "--runtime-server" not in runs, "client stage pulls libtorch")
        else:
            check("--runtime-server" in runs, f"stage {name} does not install --runtime-server")
    # The client runtime set itself carries no libtorch.
    deps = (src / "scripts/install-deps").read_text()
    m = re.search(r"client_rt=\(([^)]*)\)", deps, re.S)
    check(m and "torch" not in m.group(1), "install-deps client_rt includes libtorch")
    check(any(i == "HEALTHCHECK" and "/opt/reloc/bin/healthcheck" in r for i, r in stages["server"]["instrs"]),
          "server stage: no HEALTHCHECK calling /opt/reloc/bin/healthcheck")
    return stages


def dep_ok(svc, dep):
    d = svc.get("depends_on", {})
    return d.get(dep, {}).get("condition") == "service_completed_successfully"


def check_compose(src, stages):
    doc = yaml.safe_load((src / "docker/compose.yaml").read_text())
    services = doc.get("services", {})
    for s in ("pki", "sim", "train", "server", "trainer", "discovery"):
        check(s in services, f"compose: service '{s}' missing")
    robots = sorted(s for s in services if s.startswith("robot-"))
    check(len(robots) >= 2, "compose: fewer than two robots")
    targets = {"client", "server", "trainer"}
    for name, svc in services.items():
        b = svc.get("build", {})
        check(b.get("target") in targets and b.get("target") in stages, f"compose {name}: build target {b.get('target')}")
        check(b.get("dockerfile") == "docker/Dockerfile" and b.get("context") == "..",
              f"compose {name}: build context must be the repo root with docker/Dockerfile")
        check(svc.get("image", "").startswith(f"reloc-{b.get('target')}"), f"compose {name}: image/target mismatch")
        for vol in svc.get("volumes", []):
            vname = vol.split(":")[0]
            check(vname in doc.get("volumes", {}), f"compose {name}: volume {vname} not declared")
        mounts = {v.split(":")[0]: v.split(":")[1] for v in svc.get("volumes", [])}
        if name != "pki":
            check("pki-ca" not in mounts, f"compose {name}: mounts the CA keys (pki-ca)")
        if name in ("discovery", "sim", "pki", "train"):  # no DDS participant in these
            continue
        env = svc.get("environment", {})
        for k in ("RELOC_DOMAIN", "RELOC_DDS_PROFILE", "RELOC_DDS_PROFILES_FILE"):
            check(k in env, f"compose {name}: env {k} missing")
        check(str(env.get("RELOC_DDS_PROFILE")).endswith(":-udp}"), f"compose {name}: default DDS profile is not udp")
        check("${RELOC_DOMAIN" in str(env.get("RELOC_DOMAIN")), f"compose {name}: domain not from $RELOC_DOMAIN")
        # Secure by default: its own bundle (and no other participant's) where RELOC_SECURITY_DIR points.
        check(env.get("RELOC_SECURITY_DIR") == "${RELOC_SECURITY_DIR-/run/reloc/pki}",
              f"compose {name}: DDS Security not on by default")
        own = "pki-" + ("server-1" if name == "server" else name)
        check(mounts.get(own) == "/run/reloc/pki", f"compose {name}: its bundle {own} not at /run/reloc/pki")
        others = sorted(v for v in mounts if v.startswith("pki-") and v not in (own, "pki-monitor"))
        check(not others, f"compose {name}: mounts other participants' bundles {others}")
        check(dep_ok(svc, "pki"), f"compose {name}: does not wait for the pki service")
        check("ipc" not in svc and "network_mode" not in svc, f"compose {name}: SHM/host mode must stay commented out")
        cmd = svc.get("command", [])
        cmdline = " ".join(cmd) if isinstance(cmd, list) else str(cmd)
        if name in ("server", "trainer") or name.startswith("robot-"):
            check("--domain ${RELOC_DOMAIN:-0}" in cmdline, f"compose {name}: --domain not passed")
    srv = services["server"]
    check("--server-id" in srv["command"], "compose server: no --server-id")
    sid = srv["command"][srv["command"].index("--server-id") + 1]
    check(srv["environment"].get("RELOC_SERVER_ID") == sid, "compose server: RELOC_SERVER_ID != --server-id")
    check(srv.get("healthcheck", {}).get("test") == ["CMD", "/opt/reloc/bin/healthcheck"], "compose server: healthcheck")
    check(srv["command"][:4] == ["--backbone", "/models/backbone.safetensors", "--scenes", "/models/scenes"],
          "compose server: models layout differs from the Dockerfile's default CMD")
    check(services["trainer"]["command"][0] == "serve", "compose trainer: not `serve`")
    seqs = set()
    for r in robots:
        svc = services[r]
        cmd = svc["command"]
        check(services[r]["build"]["target"] == "client", f"{r}: not the client image")
        check(cmd[0] == "replay", f"{r}: not a replay")
        seqs.add(cmd[cmd.index("--sequence") + 1])
        check(cmd[cmd.index("--robot-id") + 1] == r, f"{r}: robot id differs from the service name")
        dep = svc.get("depends_on", {})
        check(dep.get("server", {}).get("condition") == "service_healthy", f"{r}: does not wait for a healthy server")
        check(dep.get("sim", {}).get("condition") == "service_completed_successfully", f"{r}: does not wait for sim")
    check(len(seqs) == len(robots), "compose: robots replay the same traversal")
    sim_cmd = " ".join(services["sim"]["command"])
    n_test = max([int(n) for n in re.findall(r"--test (\d+)", sim_cmd)] or [0])
    check(n_test >= len(robots), f"compose sim makes {n_test} test traversals for {len(robots)} robots")
    pki = services["pki"]
    pki_cmd = " ".join(pki["command"])
    check("make-pki --out /pki" in pki_cmd, "compose pki: does not run make-pki into /pki")
    for n in ["server-1", "trainer", "monitor"] + robots:
        check(f"pki-{n}" in doc.get("volumes", {}), f"compose: no bundle volume pki-{n}")
        check(n in pki_cmd, f"compose pki: makes no bundle for {n}")
    check(srv["environment"].get("RELOC_HEALTH_SECURITY_DIR") == "${RELOC_SECURITY_DIR-/run/reloc/monitor}",
          "compose server: the health check has no identity of its own")
    disc = services["discovery"]
    check(disc.get("profiles") == ["discovery"], "compose discovery: not behind the 'discovery' profile")
    ip = disc["networks"]["reloc"]["ipv4_address"]
    check(disc.get("entrypoint") == ["fastdds", "discovery", "-i", "0", "-l", ip, "-p", "11811"],
          "compose discovery: entrypoint (bound to its fleet-network address, not 0.0.0.0)")
    check(all(not str(p).startswith("11811") for p in disc.get("ports", [])),
          "compose discovery: published on every host interface")
    return ip


def strip_comments(xml):
    return re.sub(r"<!--.*?-->", "", xml, flags=re.S)


def check_discovery_profiles(src, ip):
    shipped = ET.fromstring(strip_comments((src / "dds/profiles/reloc_profiles.xml").read_text()))
    disc = ET.fromstring(strip_comments((src / "docker/reloc_discovery_profiles.xml").read_text()))
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}

    def qos(root):
        out = {}
        for tag in ("transport_descriptors", "data_writer", "data_reader"):
            for el in root.iter(f"{{{ns['f']}}}{tag}"):
                out[(tag, el.get("profile_name"))] = ET.tostring(el)
        return out

    check(qos(shipped) == qos(disc), "discovery profiles: transports/QoS differ from dds/profiles/reloc_profiles.xml")
    for p in disc.iter(f"{{{ns['f']}}}participant"):
        name = p.get("profile_name")
        proto = p.find(".//f:discoveryProtocol", ns)
        check(proto is not None and proto.text == "CLIENT", f"discovery profile {name}: not a CLIENT")
        addr = p.find(".//f:RemoteServer//f:address", ns)
        check(addr is not None and addr.text == ip, f"discovery profile {name}: server address != compose {ip}")
    names = {p.get("profile_name") for p in disc.iter(f"{{{ns['f']}}}participant")}
    want = {p.get("profile_name") for p in shipped.iter(f"{{{ns['f']}}}participant")}
    check(names == want, f"discovery profiles: participant profiles {names}, want those of the shipped file {want}")
    df = (src / "docker/Dockerfile").read_text()
    check("reloc_discovery_profiles.xml" in df, "Dockerfile does not ship docker/reloc_discovery_profiles.xml")


def check_deploy_hosts(src):
    """scripts/deploy-hosts writes parseable host scripts and a discovery file with the address."""
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([str(src / "scripts/deploy-hosts"), "--discovery", "10.1.2.3", "--domain", "9", "--out", d,
                            "--server", "10.1.2.11=town,harbour", "--server", "10.1.2.12=town",
                            "--robot", "10.1.2.21=robot-1:town:/data/town:test_00"], capture_output=True, text=True)
        if not check(r.returncode == 0, f"deploy-hosts failed: {r.stderr}"):
            return
        scripts = sorted(Path(d).glob("host-*.sh"))
        check(len(scripts) == 4, f"deploy-hosts wrote {len(scripts)} host scripts, want 4")
        for f in scripts:
            check(subprocess.run(["bash", "-n", str(f)]).returncode == 0, f"{f.name}: bash syntax error")
        text = (Path(d) / "host-10.1.2.11.sh").read_text()
        check("--scene-bundle /models/scenes/harbour.safetensors" in text and "--domain 9" in text,
              "deploy-hosts: server command lacks its scenes or domain")
        disc = ET.fromstring(strip_comments((Path(d) / "reloc_discovery_profiles.xml").read_text()))
        addrs = [a.text for a in disc.iter("{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}address")]
        check(addrs == ["10.1.2.3"] * 3, f"deploy-hosts: discovery addresses {addrs}")
        bad = subprocess.run([str(src / "scripts/deploy-hosts"), "--discovery", "host-name", "--server", "a=b",
                              "--out", d], capture_output=True, text=True)
        check(bad.returncode == 2, "deploy-hosts accepted a host name as discovery address")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source", required=True, type=Path)
    ap.add_argument("--build", type=Path)
    a = ap.parse_args()
    stages = check_dockerfile(a.source, a.build)
    ip = check_compose(a.source, stages)
    check_discovery_profiles(a.source, ip)
    check_deploy_hosts(a.source)
    for e in errors:
        print("FAIL:", e)
    print(f"check_deploy: {len(errors)} problem(s)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
