"""A corpus of bad archives and command lines for the masters, made from dist/GyroscopeLoop.ssp (no binary
blob is committed): each case is an SSP (or the packaged one) with the arguments to run it with, and the
refusal each master must give. `python tests/bad_inputs.py FOLDER` writes the archives and prints the
cases; tests/test_bad_inputs.py runs every case against both masters."""

import dataclasses
import io
import pathlib
import stat
import sys
import warnings
import zipfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
SSP = ROOT / "dist" / "GyroscopeLoop.ssp"


@dataclasses.dataclass
class Case:
    name: str
    # Arguments after --ssp PATH for both masters (the Python runner also gets --out).
    arguments: list
    # What each master's refusal says (a substring of its standard error).
    native: str
    python: str
    # The SSP: None for the packaged one, else a function (folder) -> path.
    build: object = None


def _entries(path=SSP):
    with zipfile.ZipFile(path) as archive:
        return [(info, archive.read(info.filename)) for info in archive.infolist()]


def _write(path, entries):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns of a duplicate name, which one case wants
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out:
            for info, data in entries:
                out.writestr(info, data)
    return path


def _info(name, mode=0o100644):
    info = zipfile.ZipInfo(name)
    info.external_attr = mode << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def _with_ssd(change):
    def build(folder):
        entries = [(info, change(data.decode()).encode() if info.filename == "SystemStructure.ssd" else data)
                   for info, data in _entries()]
        return _write(folder / "case.ssp", entries)
    return build


def _added(*extra):
    def build(folder):
        return _write(folder / "case.ssp", _entries() + [(_info(name, mode), data) for name, mode, data in extra])
    return build


def _changed_plant(change):
    """The SSP with its plant FMU rebuilt: change(entries of the FMU) -> entries."""
    def build(folder):
        entries = []
        for info, data in _entries():
            if info.filename == "resources/GyroscopePlant.fmu":
                with zipfile.ZipFile(io.BytesIO(data)) as fmu:
                    inner = [(i, fmu.read(i.filename)) for i in fmu.infolist()]
                buffer = io.BytesIO()
                with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
                    for i, d in change(inner):
                        out.writestr(i, d)
                data = buffer.getvalue()
            entries.append((info, data))
        return _write(folder / "case.ssp", entries)
    return build


def _link_instead_of(name, target):
    def change(entries):
        return [(_info(name, stat.S_IFLNK | 0o777), target.encode()) if i.filename == name else (i, d)
                for i, d in entries]
    return change


def _identifier(identifier):
    def change(entries):
        return [(i, d.replace(b'modelIdentifier="GyroscopePlant"', f'modelIdentifier="{identifier}"'.encode()))
                if i.filename == "modelDescription.xml" else (i, d) for i, d in entries]
    return change


PLANT_U_X = '<ssd:Connection startElement="controller" startConnector="u_x" endElement="plant" endConnector="u_x"/>'
SHORT = ["--stop", "0.01"]

CASES = [
    Case("zip-slip entry", SHORT, "the entry '../evil.txt' would leave the archive's folder",
         "the entry '../evil.txt' would leave the archive's folder", _added(("../evil.txt", 0o100644, b"evil"))),
    Case("absolute entry", SHORT, "would leave the archive's folder", "would leave the archive's folder",
         _added(("/tmp/evil.txt", 0o100644, b"evil"))),
    Case("symlink in the SSP", SHORT, "is a symbolic link", "is a symbolic link",
         _added(("resources/link.ssv", stat.S_IFLNK | 0o777, b"/etc/passwd"))),
    Case("symlinked binary", SHORT, "is a symbolic link", "is a symbolic link",
         _changed_plant(_link_instead_of("binaries/linux64/GyroscopePlant.so", "/bin/true"))),
    Case("symlinked model description", SHORT, "is a symbolic link", "is a symbolic link",
         _changed_plant(_link_instead_of("modelDescription.xml", "/etc/passwd"))),
    Case("modelIdentifier with a path", SHORT, "modelIdentifier '../../x/evil' is not a plain name",
         "modelIdentifier '../../x/evil' is not a plain name", _changed_plant(_identifier("../../x/evil"))),
    Case("component source outside the archive", SHORT, "is not a resources/<model>.fmu file",
         "is not a resources/<model>.fmu file",
         _with_ssd(lambda t: t.replace('source="resources/GyroscopePlant.fmu"', 'source="../GyroscopePlant.fmu"'))),
    Case("absolute component source", SHORT, "is not a resources/<model>.fmu file",
         "is not a resources/<model>.fmu file",
         _with_ssd(lambda t: t.replace('source="resources/GyroscopePlant.fmu"', 'source="/tmp/GyroscopePlant.fmu"'))),
    Case("SSD larger than the XML limit", SHORT, "SystemStructure.ssd is larger than the limit of 16777216 bytes",
         "SystemStructure.ssd is larger than the limit of 16777216 bytes",
         _with_ssd(lambda t: t.replace("<ssd:System ", "<!--" + " " * (17 << 20) + "-->\n  <ssd:System ", 1))),
    Case("entry past the size limit", SHORT, "more than the limit of 268435456", "more than the limit of 268435456",
         _added(("resources/big.bin", 0o100644, bytes(300 << 20)))),
    Case("an FMU's entry past the size limit", SHORT, "more than the limit of 268435456",
         "more than the limit of 268435456",
         _changed_plant(lambda entries: entries + [(_info("resources/big.bin"), bytes(300 << 20))])),
    Case("too many entries", SHORT, "more than the limit of 10000", "more than the limit of 10000",
         _added(*[(f"resources/many/{k}.txt", 0o100644, b"") for k in range(10_001)])),
    Case("two SystemStructure.ssd", SHORT, "the entry 'SystemStructure.ssd' appears twice",
         "the entry 'SystemStructure.ssd' appears twice",
         lambda folder: _write(folder / "case.ssp", _entries() + [(_info("SystemStructure.ssd"), b"<x/>")])),
    Case("truncated SSD", SHORT, "elements still open (truncated?)", "SystemStructure.ssd: ",
         _with_ssd(lambda t: t[: t.index("<ssd:Connections>")])),
    Case("an input driven twice", SHORT, "plant.u_x is driven by two connections",
         "plant.u_x is driven by two connections",
         _with_ssd(lambda t: t.replace(PLANT_U_X, PLANT_U_X + PLANT_U_X.replace('startConnector="u_x"', 'startConnector="u_y"')))),
    Case("two components of one name", SHORT, "two components are named 'plant'", "two components are named 'plant'",
         _with_ssd(lambda t: t.replace('name="excitation"', 'name="plant"'))),
    Case("a connection to a missing element", SHORT, "no element 'ghost'", "no element 'ghost'",
         _with_ssd(lambda t: t.replace(PLANT_U_X, PLANT_U_X.replace('endElement="plant"', 'endElement="ghost"')))),
    Case("a connection from an input", SHORT, "plant.u_x is input, not an output", "plant.u_x is input, not an output",
         _with_ssd(lambda t: t.replace(PLANT_U_X, PLANT_U_X.replace('startElement="controller"', 'startElement="plant"')))),
    Case("a step that does not divide the run", ["--step", "0.3", "--stop", "1"], "does not divide the run",
         "does not divide the run"),
    Case("a step longer than the run", ["--step", "7", "--stop", "10"], "does not divide the run",
         "does not divide the run"),
    Case("a stop time of 1e308", ["--stop", "1e308"], "more than this master's limit", "more than this runner's limit"),
    Case("a step of 1e-12", ["--step", "1e-12", "--stop", "1"], "more than this master's limit",
         "more than this runner's limit"),
    Case("a trace larger than the memory limit", ["--stop", "10000"], "more than the limit of 4294 MB",
         "more than the limit of 4294 MB"),
    Case("a stop time that is not a number", ["--stop", "nan"], "nan is not finite", "nan is not finite"),
    Case("a negative step", ["--step", "-1"], "-1 is not positive", "-1 is not positive"),
    Case("an override the step would replace", ["--set", "controller.sample_period=0.001", "--stop", "0.01"],
         "controller.sample_period is the SSP's step parameter", "controller.sample_period is the SSP's step parameter"),
    Case("an output in a missing folder", SHORT + ["--out", "/nonexistent/folder/run.csv"], "cannot write",
         "cannot write"),
]


def main(folder):
    folder = pathlib.Path(folder)
    for k, case in enumerate(CASES):
        target = folder / f"{k:02d}"
        target.mkdir(parents=True, exist_ok=True)
        path = case.build(target) if case.build else SSP
        print(f"{case.name}: --ssp {path} {' '.join(case.arguments)}")


if __name__ == "__main__":
    main(sys.argv[1])
