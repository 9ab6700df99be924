#!/usr/bin/env python3
"""Writes a dpkg database for a root of extracted Debian packages, so that dpkg-shlibdeps can
name the packages behind the libraries a cross-built binary links.

`mmdebstrap --variant=extract` (tools/setup.sh --cross-arm64) unpacks the arm64 packages without
installing them: the root has no dpkg status. dpkg-shlibdeps finds a library by path, asks
`dpkg-query --search` which package holds that path, and reads that package's symbols or shlibs
file from the database. This script gives dpkg-query what it asks for, from the .deb files
themselves (dpkg-deb does the reading):

- `status`: each package's control fields, marked installed;
- `info/NAME.list`: the package's files, each with PREFIX in front, because the libraries are
  found where the root lies on this host (dpkg-shlibdeps -l PREFIX/usr/lib/aarch64-linux-gnu);
- `info/NAME.symbols`, `info/NAME.shlibs`: copied from the package's control archive.

NAME is `package:arch` for a Multi-Arch: same package, `package` otherwise, as dpkg names them.
The build uses it through DPKG_ADMINDIR (cmake/packaging.cmake).

Usage: sysroot_dpkg_db.py --debs DIR --prefix ROOT_PATH --admindir OUT
"""
import argparse
import io
import pathlib
import subprocess
import sys
import tarfile


def control_fields(deb: pathlib.Path) -> str:
    return subprocess.run(["dpkg-deb", "--field", str(deb)], check=True, capture_output=True,
                          text=True).stdout


def field(control: str, name: str) -> str:
    for line in control.splitlines():
        if line.lower().startswith(name.lower() + ":"):
            return line.split(":", 1)[1].strip()
    return ""


def tar_of(deb: pathlib.Path, part: str) -> tarfile.TarFile:
    data = subprocess.run(["dpkg-deb", part, str(deb)], check=True, capture_output=True).stdout
    return tarfile.open(fileobj=io.BytesIO(data))


def file_list(deb: pathlib.Path, prefix: str) -> list[str]:
    paths = []
    with tar_of(deb, "--fsys-tarfile") as tar:
        for member in tar.getmembers():
            path = member.name.lstrip(".").rstrip("/")
            paths.append(prefix + path if path else prefix)
    return paths


def control_files(deb: pathlib.Path, names: tuple[str, ...]) -> dict[str, bytes]:
    """The named files of the package's control archive that it has, read in one pass."""
    found = {}
    with tar_of(deb, "--ctrl-tarfile") as tar:
        for member in tar.getmembers():
            name = member.name.lstrip("./")
            if name in names and member.isfile():
                extracted = tar.extractfile(member)
                if extracted:
                    found[name] = extracted.read()
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--debs", required=True, type=pathlib.Path)
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--admindir", required=True, type=pathlib.Path)
    args = parser.parse_args()

    debs = sorted(args.debs.glob("*.deb"))
    if not debs:
        print(f"sysroot_dpkg_db: no .deb in {args.debs}", file=sys.stderr)
        return 1
    prefix = args.prefix.rstrip("/")
    info = args.admindir / "info"
    info.mkdir(parents=True, exist_ok=True)
    (args.admindir / "updates").mkdir(exist_ok=True)
    (args.admindir / "triggers").mkdir(exist_ok=True)
    # The database layout with package:arch names (dpkg's "format 1").
    (info / "format").write_text("1\n")
    stanzas = []
    architectures = set()
    for deb in debs:
        control = control_fields(deb)
        package = field(control, "Package")
        arch = field(control, "Architecture")
        architectures.add(arch)
        name = f"{package}:{arch}" if field(control, "Multi-Arch") == "same" else package
        lines = control.rstrip("\n").splitlines()
        # Status goes after Package, where dpkg writes it.
        stanzas.append("\n".join([lines[0], "Status: install ok installed"] + lines[1:]))
        (info / f"{name}.list").write_text("\n".join(file_list(deb, prefix)) + "\n")
        for part, content in control_files(deb, ("symbols", "shlibs")).items():
            (info / f"{name}.{part}").write_bytes(content)
    (args.admindir / "status").write_text("\n\n".join(stanzas) + "\n")
    foreign = sorted(architectures - {"all", "amd64"})
    (args.admindir / "arch").write_text("\n".join(["amd64"] + foreign) + "\n")
    print(f"sysroot_dpkg_db: {len(debs)} packages into {args.admindir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
