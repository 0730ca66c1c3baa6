"""The packaged shared library itself (issue "FMU robustness and portability", item 3),
read with pyelftools from binaries/linux64/<modelIdentifier>.so in each FMU:

* portable: no symbol version above GLIBC_2.17 (and GCC_4.8.0 for libgcc_s), so the FMU
  loads on RHEL/CentOS 7 and later, Ubuntu 20.04, Debian 11; only the C runtime's
  libraries are NEEDED (no libstdc++, nothing of the build machine);
* exports exactly the 34 FMI 2.0 functions (no Rust runtime or dependency symbols);
* stripped: no debug sections, no static symbol table, under 10 MB.

scripts/build-fmu builds it with cargo-zigbuild against glibc 2.17; when it falls back
to the build machine's toolchain, the glibc test here fails, naming the symbols.
"""

import re
import zipfile

import pytest
from elftools.elf.dynamic import DynamicSection
from elftools.elf.elffile import ELFFile
from elftools.elf.gnuversions import GNUVerNeedSection, GNUVerSymSection

from conftest import CONTROLLER_FMU_PATH, FMU_PATH, NREL5MW_TORQUE_FMU_PATH, ROTOR_FMU_PATH, TORQUE_FMU_PATH

GLIBC_MAX = (2, 17)
GCC_MAX = (4, 8, 0)  # libgcc_s of GCC 4.8, the compiler of glibc-2.17 systems (RHEL/CentOS 7)
MAX_SIZE = 10_000_000  # bytes

# The C runtime's libraries, present on every glibc system.
ALLOWED_NEEDED = {
    "libc.so.6",
    "libm.so.6",
    "libpthread.so.0",
    "libdl.so.2",
    "librt.so.1",
    "libgcc_s.so.1",
    "ld-linux-x86-64.so.2",
}

FMI2_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging",
    "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
    "fmi2Terminate", "fmi2Reset",
    "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
    "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString",
    "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep",
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}  # fmt: skip
assert len(FMI2_FUNCTIONS) == 34

# Symbol kinds that carry code or data (a version-definition symbol is ABS OBJECT: excluded below).
EXPORT_TYPES = {"STT_FUNC", "STT_OBJECT", "STT_TLS", "STT_GNU_IFUNC", "STT_COMMON", "STT_LOOS"}

FMUS = {
    "speed": FMU_PATH,
    "torque": TORQUE_FMU_PATH,
    "nrel5mw_torque": NREL5MW_TORQUE_FMU_PATH,
    "rotor": ROTOR_FMU_PATH,
    "controller": CONTROLLER_FMU_PATH,
}

# The controller FMU's DISCON library (ROSCO's wheel build) and the runtime
# libraries packaged with it: their floor is the controller FMU's.
DISCON_GLIBC_MAX = (2, 27)
DISCON_SYSTEM_NEEDED = ALLOWED_NEEDED | {"libz.so.1"}


def _version(s):
    return tuple(int(p) for p in s.split("."))


def _sort_key(ver):
    """GLIBC_2.2.5 before GLIBC_2.17."""
    name, _, num = ver.partition("_")
    return name, tuple(int(p) if p.isdigit() else 0 for p in num.split("."))


def _fmt(v):
    return ".".join(map(str, v))


@pytest.fixture(scope="module", params=sorted(FMUS))
def so(request, tmp_path_factory):
    """(name in the FMU, path of the extracted library)."""
    path = FMUS[request.param]
    if not path.is_file():
        pytest.fail(f"FMU not found at {path} (build it with scripts/build-fmu)")
    with zipfile.ZipFile(path) as z:
        libs = [n for n in z.namelist() if re.fullmatch(r"binaries/linux64/[^/]+\.so", n)]
        assert len(libs) == 1, f"{path.name}: expected one binaries/linux64/*.so, found {libs}"
        out = tmp_path_factory.mktemp(request.param) / libs[0].rsplit("/", 1)[1]
        out.write_bytes(z.read(libs[0]))
    return f"{path.name}:{libs[0]}", out


def _needed_versions(elf):
    """{version index: (library, version name)} of .gnu.version_r."""
    out = {}
    for sec in elf.iter_sections():
        if isinstance(sec, GNUVerNeedSection):
            for verneed, auxes in sec.iter_versions():
                for aux in auxes:
                    out[aux["vna_other"]] = (verneed.name, aux.name)
    return out


def _undefined_by_version(elf):
    """{version index: [names of the undefined dynamic symbols bound to it]}."""
    dynsym = elf.get_section_by_name(".dynsym")
    versym = next((s for s in elf.iter_sections() if isinstance(s, GNUVerSymSection)), None)
    out = {}
    if dynsym is None or versym is None:
        return out
    for i, sym in enumerate(dynsym.iter_symbols()):
        if sym.entry.st_shndx != "SHN_UNDEF" or not sym.name:
            continue
        ndx = versym.get_symbol(i).entry["ndx"]
        if isinstance(ndx, int):
            out.setdefault(ndx & 0x7FFF, []).append(sym.name)
    return out


def test_elf_kind(so):
    name, path = so
    with open(path, "rb") as f:
        elf = ELFFile(f)
        assert elf.elfclass == 64, f"{name}: ELFCLASS{elf.elfclass}, expected 64"
        assert elf["e_machine"] == "EM_X86_64", f"{name}: machine {elf['e_machine']}"
        assert elf["e_type"] == "ET_DYN", f"{name}: type {elf['e_type']}, expected a shared object"


def test_symbol_versions_at_most_glibc_2_17(so):
    name, path = so
    with open(path, "rb") as f:
        elf = ELFFile(f)
        needed = _needed_versions(elf)
        users = _undefined_by_version(elf)
    assert needed, f"{name}: no .gnu.version_r (not a glibc-linked library?)"
    bad = []
    for ndx, (lib, ver) in sorted(needed.items(), key=lambda kv: (kv[1][0], _sort_key(kv[1][1]))):
        syms = ", ".join(sorted(users.get(ndx, []))) or "no symbol"
        m = re.fullmatch(r"GLIBC_(\d+(?:\.\d+)+)", ver)
        g = re.fullmatch(r"GCC_(\d+(?:\.\d+)+)", ver)
        if m:
            if _version(m.group(1)) > GLIBC_MAX:
                bad.append(f"{ver} (from {lib}) needed by {syms}: above GLIBC_{_fmt(GLIBC_MAX)}")
        elif g:
            if lib != "libgcc_s.so.1" or _version(g.group(1)) > GCC_MAX:
                bad.append(f"{ver} (from {lib}) needed by {syms}: above GCC_{_fmt(GCC_MAX)} of libgcc_s")
        else:
            bad.append(f"unexpected version {ver} (from {lib}) needed by {syms}")
    assert not bad, (
        f"{name} needs newer symbol versions than glibc {_fmt(GLIBC_MAX)} has "
        "(scripts/build-fmu fell back to the build machine's glibc?):\n  " + "\n  ".join(bad)
    )


def test_needed_libraries_are_the_c_runtime(so):
    name, path = so
    with open(path, "rb") as f:
        elf = ELFFile(f)
        dyn = next(s for s in elf.iter_sections() if isinstance(s, DynamicSection))
        needed = [t.needed for t in dyn.iter_tags("DT_NEEDED")]
        rpath = [t.entry.d_tag for t in dyn.iter_tags() if t.entry.d_tag in ("DT_RPATH", "DT_RUNPATH")]
    bad = [n for n in needed if n not in ALLOWED_NEEDED]
    assert not bad, f"{name} needs libraries outside the C runtime: {bad} (all NEEDED: {needed})"
    assert not rpath, f"{name} has {rpath}: a build machine's search path"


def test_exports_exactly_the_fmi2_functions(so):
    name, path = so
    with open(path, "rb") as f:
        elf = ELFFile(f)
        dynsym = elf.get_section_by_name(".dynsym")
        assert dynsym is not None, f"{name}: no .dynsym"
        exported, kinds = set(), {}
        for sym in dynsym.iter_symbols():
            e = sym.entry
            if (
                sym.name
                and e.st_shndx not in ("SHN_UNDEF", "SHN_ABS")
                and e.st_info.bind in ("STB_GLOBAL", "STB_WEAK", "STB_GNU_UNIQUE")
                and e.st_other.visibility in ("STV_DEFAULT", "STV_PROTECTED")
                and e.st_info.type in EXPORT_TYPES
            ):
                exported.add(sym.name)
                kinds[sym.name] = e.st_info.type
    extra = sorted(exported - FMI2_FUNCTIONS)
    missing = sorted(FMI2_FUNCTIONS - exported)
    assert not extra and not missing, (
        f"{name} exports {len(exported)} symbols, expected the 34 fmi2 functions:"
        + (f"\n  extra: {', '.join(f'{s} ({kinds[s]})' for s in extra)}" if extra else "")
        + (f"\n  missing: {', '.join(missing)}" if missing else "")
    )
    not_func = sorted(s for s in exported if kinds[s] != "STT_FUNC")
    assert not not_func, f"{name}: fmi2 symbols that are not functions: {not_func}"


def test_stripped_and_small(so):
    name, path = so
    with open(path, "rb") as f:
        elf = ELFFile(f)
        debug = [s.name for s in elf.iter_sections() if s.name.startswith((".debug", ".zdebug"))]
        symtab = elf.get_section_by_name(".symtab") is not None
    assert not debug, f"{name} has debug sections: {', '.join(debug)}"
    assert not symtab, f"{name} is not stripped: it has a static symbol table (.symtab)"
    size = path.stat().st_size
    assert size < MAX_SIZE, f"{name} is {size / 1e6:.1f} MB, limit {MAX_SIZE / 1e6:.0f} MB"


def test_the_controllers_discon_libraries_need_glibc_2_27_and_bring_what_else_they_need(tmp_path):
    """ROSCO's libdiscon.so and its libgfortran, libquadmath, libmvec (the
    rosco wheel's, packaged under resources/discon/): the controller FMU
    loads on glibc 2.27 or newer (Ubuntu 18.04, RHEL 8, Debian 10), and every
    library they need is packaged or a system one (the C runtime and zlib)."""
    with zipfile.ZipFile(CONTROLLER_FMU_PATH) as z:
        libs = [n for n in z.namelist() if n.startswith("resources/discon/") and ".so" in n]
        assert any(n.endswith("/libdiscon.so") for n in libs), libs
        sonames, needed, worst = set(), set(), (0,)
        for n in libs:
            out = tmp_path / n.rsplit("/", 1)[1]
            out.write_bytes(z.read(n))
            with open(out, "rb") as f:
                elf = ELFFile(f)
                dyn = next(s for s in elf.iter_sections() if isinstance(s, DynamicSection))
                for tag in dyn.iter_tags():
                    if tag.entry.d_tag == "DT_NEEDED":
                        needed.add(tag.needed)
                    elif tag.entry.d_tag == "DT_SONAME":
                        sonames.add(tag.soname)
                for lib, ver in _needed_versions(elf).values():
                    if re.fullmatch(r"GLIBC_[0-9.]+", ver):
                        worst = max(worst, _version(ver[6:]))
                    elif ver.startswith("GLIBC_"):
                        # the wheel's libmvec (glibc 2.28's) reads the loader's
                        # CPU features: as portable as ROSCO's own PyPI wheel
                        assert (ver, n.rsplit("/", 1)[1].startswith("libmvec")) == ("GLIBC_PRIVATE", True), (n, ver)
    assert worst <= DISCON_GLIBC_MAX, f"the DISCON libraries need GLIBC_{_fmt(worst)}"
    assert needed - sonames <= DISCON_SYSTEM_NEEDED, needed - sonames - DISCON_SYSTEM_NEEDED
