#!/usr/bin/python3
"""oscillator.py: the oscillator node of docs/protocol.md §13, in Python, without quicksand's C++.

It plays one mass of the two-mass coupling test problem in the DEM or the CFD role, against
oscillator_node or against itself, and gives the C++ node's numbers bit for bit. It needs
Debian's python3-zmq and python3-protobuf, the bindings of proto/quicksand/wire/v1/messages.proto
and of its own settings schema py_oscillator.proto (package quicksand.pyoscillator.v1), which the
build makes in build/gen-python. Another folder of bindings is given with QS_PYTHON_GEN.

    oscillator.py --connect ENDPOINT --role dem|cfd [--fault=WRONG_PROTOCOL]

The coordinator launches it (`--set dem.launch.program=$PWD/examples/python_oscillator/oscillator.py`)
or it is started by hand for `coordinator run ... --attach ROLE=ENDPOINT`. It uses the socket
only (no shared memory) and writes no output files.
"""
import bisect
import math
import os
import re
import struct
import sys
import time

PROGRAM = "oscillator.py"
VERSION = "1.0"
ROLE_NAME = next((b for a, b in zip(sys.argv, sys.argv[1:]) if a == "--role"), "")   # the log's prefix
_LEVELS = {"debug": 0, "info": 1, "warn": 2, "error": 3}
_LOG_LEVEL = _LEVELS.get(os.environ.get("QS_LOG", "info"), 1)


def log(level, text):
    """Diagnostics go to stderr (the coordinator keeps it in <out>/logs/<role>.log), as the SDK's."""
    if _LEVELS[level] >= _LOG_LEVEL:
        prefix = f"{PROGRAM}/{ROLE_NAME}" if ROLE_NAME in ("dem", "cfd") else PROGRAM
        print(f"[{prefix}] {level}: {text}", file=sys.stderr, flush=True)


def fail_to_start(where, what, fix):
    """A missing module or binding: nothing can be said over the protocol, so say it on stderr."""
    log("error", f"{where}: {what}\n  rule: the Python node needs python3-zmq, python3-protobuf and "
                 f"its generated bindings\n  fix:  {fix}")
    sys.exit(2)


try:
    import zmq
    from zmq.utils.monitor import recv_monitor_message
    from google.protobuf import descriptor_pool, text_format
    from google.protobuf.descriptor import FieldDescriptor
except ImportError as e:
    fail_to_start(sys.executable, f"cannot import a module ({e})",
                  "install Debian's python3-zmq and python3-protobuf (tools/deps.sh does)")

GEN = os.environ.get("QS_PYTHON_GEN") or os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "gen-python")
sys.path.insert(0, GEN)
try:
    from quicksand.wire.v1 import messages_pb2 as W
    import py_oscillator_pb2 as S
except ImportError as e:
    fail_to_start(GEN, f"no generated bindings here ({e})",
                  "build them (ninja -C build makes build/gen-python), or set QS_PYTHON_GEN to their folder")

PROTOCOL = 2             # the protocol version this node speaks (docs/protocol.md §12)


# ---- errors: where, what, rule, fix (docs/config.md §5), as the C++ SDK formats them -------------

class NodeError(Exception):
    code, status = W.Error.SOLVER, 1

    def __init__(self, where, what, rule="", fix=""):
        super().__init__(f"{where}: {what}" if where else what)
        self.where, self.what, self.rule, self.fix = where, what, rule, fix

    def text(self):
        s = (self.where + ": " if self.where else "") + self.what
        if self.rule:
            s += "\n  rule: " + self.rule
        if self.fix:
            s += "\n  fix:  " + self.fix
        return s


class ConfigError(NodeError):      # the settings or the scene cannot run: Error CONFIG, exit 2
    code, status = W.Error.CONFIG, 2


class PeerError(NodeError):        # the coordinator broke the protocol: Error PROTOCOL, exit 3
    code, status = W.Error.PROTOCOL, 3


class RunError(NodeError):         # the solve failed: Error SOLVER, exit 1
    code, status = W.Error.SOLVER, 1


def edit_distance(a, b):
    """Levenshtein distance, letters compared without case (as common/src/config.cpp)."""
    a, b = a.lower(), b.lower()
    prev = list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        cur = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1]))
        prev = cur
    return prev[len(b)]


def suggestion(word, candidates, what):
    best = min(candidates, key=lambda c: edit_distance(word, c), default=None)
    if best is not None and edit_distance(word, best) <= max(2, len(word) // 3):
        return f"did you mean '{best}'?"
    return f"valid {what}: {', '.join(candidates)}"


# ---- settings: parsed with this node's own schema, line:col of the user's scene file ---------------

_TOKEN = re.compile(r"""\s+|\#[^\n]*|"(?:[^"\\\n]|\\.)*"?|'(?:[^'\\\n]|\\.)*'?"""
                    r"""|[A-Za-z_][A-Za-z0-9_]*|[-+.0-9][A-Za-z0-9_.+-]*|.""")


class SourceMap:
    """Where each field of the settings was written: `file:line:col`, or the `--set` that set it.

    Configure.settings_text keeps the scene file's line breaks (docs/protocol.md §4), so the line
    and column of a token in it are those of the user's file."""

    def __init__(self, source, text, descriptor):
        self.file, self.places = source, {}
        line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

        def place(offset):
            line = bisect.bisect_right(line_starts, offset) - 1
            col = len(text[line_starts[line]:offset].encode()) + 1   # columns count bytes, from 1
            return f"{self.file}:{line + 1}:{col}"

        tokens = [(m.group(), m.start()) for m in _TOKEN.finditer(text)
                  if not m.group()[0].isspace() and m.group()[0] != "#"]
        stack = [("", descriptor, {})]        # (path, message type, occurrences of each field)
        for i, (tok, offset) in enumerate(tokens):
            if tok in ("}", ">"):
                if len(stack) > 1:
                    stack.pop()
                continue
            nxt = tokens[i + 1][0] if i + 1 < len(tokens) else ""
            if not re.match(r"[A-Za-z_]", tok) or nxt not in (":", "{", "<"):
                continue
            path, desc, seen = stack[-1]
            f = desc.fields_by_name.get(tok) if desc is not None else None
            base = f"{path}.{tok}" if path else tok
            index = seen.get(tok, 0)
            seen[tok] = index + 1
            repeated = f is not None and f.label == FieldDescriptor.LABEL_REPEATED
            here = f"{base}[{index}]" if repeated else base
            self.places.setdefault(here, place(offset))
            self.places.setdefault(base, place(offset))
            opens = nxt in ("{", "<") or (nxt == ":" and i + 2 < len(tokens) and tokens[i + 2][0] in ("{", "<"))
            if opens:
                stack.append((here, f.message_type if f is not None else None, {}))

    def set(self, path, where):
        self.places[path] = where

    def where(self, path):
        """The place of `path` or of its closest written parent; the file when none is."""
        while path:
            if path in self.places:
                return self.places[path]
            path = path.rpartition(".")[0]
        return self.file or "(scene)"


def parse_error(e, text, source):
    """A text_format.ParseError as the project's four-part error, with "did you mean"."""
    line, col = e.GetLine(), e.GetColumn()
    message = re.sub(r"^\d+(:\d+)? : ", "", str(e))
    lines = text.split("\n")
    if line and 0 < line <= len(lines):
        current = lines[line - 1]
        if message.startswith(f"'{current}': "):          # the parser quotes the line it was in
            message = message[len(current) + 4:]
        if col:
            col = len(current[:col - 1].encode()) + 1     # characters to bytes, as the C++ parser
    where = f"{source}:{line}:{col}" if line and col else f"{source}:{line}" if line else source
    pool = descriptor_pool.Default()
    m = re.match(r'Message type "([^"]+)" has no field named "([^"]+)"', message)
    if m:
        try:
            names = [f.name for f in pool.FindMessageTypeByName(m.group(1)).fields]
        except KeyError:
            names = []
        return ConfigError(where, f"unknown field '{m.group(2)}' in {m.group(1)}",
                           "unknown fields are errors (a misspelt name would otherwise be ignored)",
                           suggestion(m.group(2), names, "fields here"))
    m = re.match(r'Enum type "([^"]+)" has no value named ([A-Za-z0-9_]+)', message)
    if m:
        try:
            names = [v.name for v in pool.FindEnumTypeByName(m.group(1)).values]
        except KeyError:
            names = []
        return ConfigError(where, f"'{m.group(2)}' is not a valid value of {m.group(1)}",
                           "an enum field takes one of its listed names", suggestion(m.group(2), names, "values"))
    return ConfigError(where, message.rstrip("."), "the settings are protobuf text format (docs/config.md)",
                       "correct the syntax at that position")


_FLOAT = re.compile(r"[+-]?(\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?|inf|infinity|nan)", re.I)
_HEXFLOAT = re.compile(r"[+-]?0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)([pP][+-]?\d+)?")
_INT_RANGE = {FieldDescriptor.CPPTYPE_INT32: (-2**31, 2**31 - 1, "32-bit integer"),
              FieldDescriptor.CPPTYPE_INT64: (-2**63, 2**63 - 1, "64-bit integer"),
              FieldDescriptor.CPPTYPE_UINT32: (0, 2**32 - 1, "non-negative 32-bit integer"),
              FieldDescriptor.CPPTYPE_UINT64: (0, 2**64 - 1, "non-negative 64-bit integer")}


def override_value(f, value, where, walked):
    """The value of an override for field `f`, checked as common/src/config.cpp checks it."""
    t = f.cpp_type
    if t in (FieldDescriptor.CPPTYPE_DOUBLE, FieldDescriptor.CPPTYPE_FLOAT):
        v = None
        if _FLOAT.fullmatch(value):
            v = float(value)
        elif _HEXFLOAT.fullmatch(value):
            v = float.fromhex(value)
        if v is None or (math.isinf(v) and "inf" not in value.lower()):
            raise ConfigError(where, f"'{value}' is not a valid number", "this field holds a number",
                              "give a number in range")
        return v
    if t in _INT_RANGE:
        lo, hi, name = _INT_RANGE[t]
        if not re.fullmatch(r"[+-]?\d+", value) or not lo <= int(value) <= hi:
            raise ConfigError(where, f"'{value}' is not a valid {name}", f"this field holds a {name}",
                              "give a number in range")
        return int(value)
    if t == FieldDescriptor.CPPTYPE_BOOL:
        if value in ("true", "True", "t", "1"):
            return True
        if value in ("false", "False", "f", "0"):
            return False
        raise ConfigError(where, f"'{value}' is not a boolean", "a boolean is true or false", "write true or false")
    if t == FieldDescriptor.CPPTYPE_ENUM:
        ev = f.enum_type.values_by_name.get(value)
        if ev is None and value.isdigit():
            ev = f.enum_type.values_by_number.get(int(value))
        if ev is None:
            raise ConfigError(where, f"'{value}' is not a valid value of '{walked}'",
                              "an enum field takes one of its listed names",
                              suggestion(value, [v.name for v in f.enum_type.values], "values"))
        return ev.number
    return value                                            # a string


def apply_override(settings, assignment, smap, prefix):
    """One Configure.overrides entry, `PATH=VALUE` with the path relative to the settings (§4)."""
    where = f"--set {prefix}{assignment}"
    path, eq, value = assignment.partition("=")
    if not eq:
        raise ConfigError(where, "no '=' in the override", "--set takes PATH=VALUE",
                          f"write it like {prefix}oscillator.mass_kg=2")
    parts = []
    for item in path.split("."):
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)(\[([0-9]{1,9})\])?", item)
        if not m:
            raise ConfigError(where, f"'{item}' is not a field name",
                              "a --set path is field names separated by dots, a repeated one with [i]",
                              f"write it like {prefix}oscillator.mass_kg=2")
        parts.append((m.group(1), int(m.group(3)) if m.group(3) else -1))
    msg, walked = settings, ""
    for k, (name, index) in enumerate(parts):
        f = msg.DESCRIPTOR.fields_by_name.get(name)
        if f is None:
            raise ConfigError(where, f"no field '{name}' in {msg.DESCRIPTOR.full_name}"
                                     + (f" (at '{walked}')" if walked else ""),
                              "a --set path names fields of the node's settings from the top of its section",
                              suggestion(name, [x.name for x in msg.DESCRIPTOR.fields], "fields here"))
        walked += ("." if walked else "") + name
        last = k + 1 == len(parts)
        repeated = f.label == FieldDescriptor.LABEL_REPEATED
        is_msg = f.cpp_type == FieldDescriptor.CPPTYPE_MESSAGE
        if repeated and index < 0 and (not last or f.cpp_type != FieldDescriptor.CPPTYPE_STRING):
            raise ConfigError(where, f"'{walked}' is a repeated field", "an element of a repeated field is named with [i]",
                              f"write {walked}[0]")
        if not repeated and index >= 0:
            raise ConfigError(where, f"'{walked}' is not a repeated field", "only repeated fields take [i]",
                              f"write {walked}")
        size = len(getattr(msg, name)) if repeated else 0
        if repeated and index > size:
            raise ConfigError(where, f"'{walked}' has {size} elements; [{index}] is past the end",
                              "[i] may name an element or the one after the last (to append)",
                              f"use an index up to {size}")
        if not last:
            if not is_msg:
                raise ConfigError(where, f"'{walked}' is a value, not a section",
                                  "only sections (messages) have fields below them", f"end the path at {walked}")
            if repeated:
                field = getattr(msg, name)
                msg = field.add() if index == size else field[index]
                walked += f"[{index}]"
            else:
                msg = getattr(msg, name)
            continue
        if is_msg:
            if value == "{}" and not repeated:
                getattr(msg, name).SetInParent()
                break
            raise ConfigError(where, f"'{walked}' is a section, not a value",
                              "--set sets one scalar field, or makes a section present with {}",
                              f"name a field inside it, or write {walked}={{}}")
        v = override_value(f, value, where, walked)
        if not repeated:
            setattr(msg, name, v)
        elif index < 0 or index == size:
            getattr(msg, name).append(v)
        else:
            getattr(msg, name)[index] = v
    smap.set(path, where)
    parent = path.rpartition(".")[0]
    while parent:                     # sections an override created point at it too
        if parent not in smap.places:
            smap.set(parent, where)
        parent = parent.rpartition(".")[0]


def parse_settings(c, role):
    """The role's section (Configure.settings_text) as PyOscillatorSettings, overrides applied."""
    settings = S.PyOscillatorSettings()
    try:
        text_format.Parse(c.settings_text, settings)
    except text_format.ParseError as e:
        raise parse_error(e, c.settings_text, c.source) from None
    smap = SourceMap(c.source, c.settings_text, settings.DESCRIPTOR)
    for o in c.overrides:
        apply_override(settings, o, smap, role + ".")
    return settings, smap


def shortest(v):
    """A double as fmt's "{}" prints it: the shortest text that reads back the same, no ".0"."""
    r = repr(v)
    return r[:-2] if r.endswith(".0") else r


def fnv1a64(text):
    h = 0xcbf29ce484222325
    for byte in text.encode():
        h = ((h ^ byte) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return f"fnv1a64:{h:016x}"


# ---- the physics: the exact solution and the integrator, in the C++ node's operation order ---------

def two_mass(m1, k1, m2, k2, kc, x10, v10, x20, v20):
    """x(t) = (x1(t), x2(t)) of both masses, by modal decomposition (examples/oscillator_node/two_mass.cpp).
    Raises ValueError when there is no oscillatory solution."""
    if m1 <= 0 or m2 <= 0:
        raise ValueError("masses must be positive")
    s1, s2 = math.sqrt(m1), math.sqrt(m2)
    a, d, b = (k1 + kc) / m1, (k2 + kc) / m2, -kc / (s1 * s2)
    th = 0.5 * math.atan2(2 * b, a - d)
    c, s = math.cos(th), math.sin(th)
    phi = ((c, s), (-s, c))
    l0 = a * c * c + 2 * b * s * c + d * s * s
    l1 = a * s * s - 2 * b * s * c + d * c * c
    if not l0 > 0 or not l1 > 0:
        raise ValueError("a mode of the system is not oscillatory")
    omega = (math.sqrt(l0), math.sqrt(l1))
    q0, dq0 = (s1 * x10, s2 * x20), (s1 * v10, s2 * v20)
    A = [p[0] * q0[0] + p[1] * q0[1] for p in phi]
    B = [(p[0] * dq0[0] + p[1] * dq0[1]) / w for p, w in zip(phi, omega)]
    sq1, sq2 = math.sqrt(m1), math.sqrt(m2)

    def position(t):
        q0_, q1_ = 0.0, 0.0
        for i in range(2):
            mode = A[i] * math.cos(omega[i] * t) + B[i] * math.sin(omega[i] * t)
            q0_ += phi[i][0] * mode
            q1_ += phi[i][1] * mode
        return q0_ / sq1, q1_ / sq2
    return position


class Mass:
    def __init__(self, m=1.0, k=1.0, x0=0.0, v0=0.0, kc=0.0):
        self.m, self.k, self.x0, self.v0, self.kc = m, k, x0, v0, kc


def partner_mass(report, partner):
    """The partner's mass from its NodeReport.values (§4); refused when it is not an oscillator."""
    names = ["mass_kg", "stiffness_n_per_m", "x0_m", "v0_m_per_s"]
    if partner == "cfd":
        names.append("coupling_stiffness_n_per_m")
    for n in names:
        if n not in report.values:
            raise ConfigError(f"the {partner} node's report", f"the {partner} node ({report.model}) reports no {n}",
                              "an oscillator node integrates one mass of a two-mass problem, the partner the other",
                              "pair oscillator.py with oscillator_node or with oscillator.py")
    v = report.values
    return Mass(v["mass_kg"], v["stiffness_n_per_m"], v["x0_m"], v["v0_m_per_s"],
                v["coupling_stiffness_n_per_m"] if partner == "cfd" else 0.0)


class Oscillator:
    def __init__(self, role):
        self.role, self.dem = role, role == "dem"
        self.out_name = "displacement" if self.dem else "force"
        self.in_name = "force" if self.dem else "displacement"
        self.x = self.v = self.t = self.err = 0.0
        self.linear = False
        self.exact = None

    def configure(self, c):
        settings, smap = parse_settings(c, self.role)
        sec = self.role
        if not settings.HasField("oscillator"):
            raise ConfigError(smap.where(""), f"{PROGRAM} needs an 'oscillator' section in {sec}",
                              "each node integrates its own mass", f"add {sec} {{ oscillator {{ ... }} }}")
        o = settings.oscillator
        self.m, self.k, self.kc = o.mass_kg, o.stiffness_n_per_m, o.coupling_stiffness_n_per_m
        self.x0, self.v0 = o.x0_m, o.v0_m_per_s
        self.substeps = max(1, c.dem_substeps) if self.dem else max(1, o.substeps)
        self.samples = max(1, o.samples_per_window)
        if not self.m > 0:
            raise ConfigError(smap.where("oscillator.mass_kg"), f"{sec}.oscillator.mass_kg is {shortest(self.m)}",
                              "a mass is positive", "set mass_kg > 0")
        if self.k < 0 or self.kc < 0:
            raise ConfigError(smap.where("oscillator.stiffness_n_per_m" if self.k < 0
                                         else "oscillator.coupling_stiffness_n_per_m"),
                              "a stiffness is negative", "stiffnesses are >= 0", "set it >= 0")
        if self.dem and self.kc != 0:
            raise ConfigError(smap.where("oscillator.coupling_stiffness_n_per_m"),
                              "the DEM-role oscillator has a coupling spring",
                              "the CFD-role node holds the spring between the masses (it sends the force)",
                              "move coupling_stiffness_n_per_m to cfd { oscillator { ... } }")
        if self.substeps % self.samples != 0:
            raise ConfigError(smap.where("oscillator.samples_per_window"),
                              f"{self.samples} samples per window do not divide {self.substeps} sub-steps",
                              "each sample falls on a sub-step", "make the sub-steps a multiple of the samples")
        if not self.dem:
            if not c.HasField("partner"):
                raise ConfigError(smap.where(""), "a CFD-role oscillator without a DEM-role partner",
                                  "the CFD role's spring joins its mass to the DEM role's",
                                  "run it with a DEM-role oscillator node")
            other = partner_mass(c.partner, "dem")
            self.partner_x0 = other.x0
            self.build_exact(other, smap.where("oscillator"))
        r = W.NodeReport(model="oscillator")
        coupling = f", coupling kc {self.kc:g} N/m" if not self.dem else ""
        r.lines.append(f"{sec} oscillator ({PROGRAM}): m {self.m:g} kg, k {self.k:g} N/m, x0 {self.x0:g} m, "
                       f"v0 {self.v0:g} m/s{coupling}")
        r.resolved_settings = text_format.MessageToString(settings)
        r.settings_hash = fnv1a64(r.resolved_settings) if r.resolved_settings else ""
        r.capabilities.checkpoint = r.capabilities.deterministic = True
        r.capabilities.reads.append(self.in_name)
        r.capabilities.writes.append(self.out_name)
        for name, v in (("mass_kg", self.m), ("stiffness_n_per_m", self.k), ("x0_m", self.x0),
                        ("v0_m_per_s", self.v0)):
            r.values[name] = v
        if not self.dem:
            r.values["coupling_stiffness_n_per_m"] = self.kc
        r.values["output_bytes_max"] = 8.0 * self.samples
        return r

    def build_exact(self, other, where):
        """The exact solution of both masses: this node's and its partner's."""
        try:
            if self.dem:
                self.exact = two_mass(self.m, self.k, other.m, other.k, self.kc, self.x0, self.v0, other.x0, other.v0)
            else:
                self.exact = two_mass(other.m, other.k, self.m, self.k, self.kc, other.x0, other.v0, self.x0, self.v0)
        except ValueError as e:
            raise ConfigError(where, f"the two-mass system has no exact solution: {e}",
                              "masses are positive and every mode oscillates (a stiffness > 0 holds each mass)",
                              "set stiffness_n_per_m > 0 on a mass, or cfd.oscillator.coupling_stiffness_n_per_m > 0") from None

    def init(self, i):
        self.t, self.linear = i.t_start_s, i.waveform == 2
        self.x, self.v = self.x0, self.v0
        if self.dem:
            if i.dem_substeps != 0 and max(1, i.dem_substeps) != self.substeps:
                raise PeerError("Init", "Init's dem_substeps differ from Configure's",
                                "the samples were checked against them", "send the same sub-steps")
            # A dry scene (no partner) runs the DEM-role mass alone: an uncoupled stand-in (kc = 0).
            other = partner_mass(i.partner, "cfd") if i.HasField("partner") else Mass(1.0, 1.0, 0.0, 0.0, 0.0)
            self.kc, self.partner_x0 = other.kc, other.x0
            self.build_exact(other, "the scene")
        value = self.x if self.dem else self.kc * (self.x - self.partner_x0)
        return [value] * self.samples

    def partner_values(self, inp):
        """The partner's field from a decoded FieldSet (t_s, {name: (dtype, values)})."""
        f = inp[1].get(self.in_name) if inp is not None else None
        if f is None or f[0] != W.F64 or len(f[1]) == 0:
            raise RunError(PROGRAM, f"the partner did not send field '{self.in_name}'",
                           "the partner of an oscillator node is an oscillator node",
                           "pair oscillator.py with oscillator_node or with oscillator.py")
        return list(f[1])

    def advance(self, window, t_start, t_end, substeps, inp, inp_start):
        span = t_end - t_start
        # The partner's samples. Data of this window (t_s == t_end) are a waveform over it; older
        # data (explicit schemes) are held at their last value. No partner (a dry scene): no force.
        samples = [0.0]
        if inp is not None or not self.dem:
            samples = self.partner_values(inp)
            if inp[0] != t_end:
                samples = samples[-1:]
        start = self.partner_values(inp_start)[-1] if inp_start is not None else samples[0]
        k = len(samples)
        piece = span / k
        linear = self.linear

        def partner(t):
            if k == 1 and not linear:
                return samples[0]
            j = 0                  # the sub-interval (t_start + j piece, t_start + (j+1) piece] that holds t
            while j + 1 < k and t > t_start + (j + 1) * piece:
                j += 1
            if not linear:
                return samples[j]
            t0 = t_start + j * piece
            v0 = start if j == 0 else samples[j - 1]
            return v0 + (samples[j] - v0) * ((t - t0) / piece)

        m, kk, kc, dem = self.m, self.k, self.kc, self.dem

        def accel(x, t):
            coupling = partner(t) if dem else kc * (partner(t) - x)
            return (-kk * x + coupling) / m

        n = max(1, substeps) if dem else self.substeps
        h = span / n
        if n < self.samples or n % self.samples != 0:
            raise RunError(f"{self.role} node, window {window}", f"{n} sub-steps cannot carry {self.samples} samples",
                           "each sample falls on a sub-step", "make the sub-steps a multiple of samples_per_window")
        every = n // self.samples
        me = 0 if dem else 1
        exact = self.exact
        x, v, err, out = self.x, self.v, self.err, []
        a = accel(x, t_start)
        for i in range(n):                                  # velocity Verlet: kick, drift, kick
            t1 = t_start + (i + 1) * h
            vh = v + 0.5 * h * a
            x += h * vh
            a = accel(x, t1)
            v = vh + 0.5 * h * a
            err = max(err, abs(x - exact(t1)[me]))
            if (i + 1) % every == 0:
                out.append(x if dem else kc * (x - partner(t1)))
        self.x, self.v, self.err, self.t = x, v, err, t_end
        if not math.isfinite(x):
            raise RunError(f"{self.role} node, window {window}", "the mass's position is not finite",
                           "the integration must stay bounded", "use a smaller window or more sub-steps")
        return out

    def save(self):
        return (self.x, self.v, self.t, self.err)

    def restore(self, state):
        self.x, self.v, self.t, self.err = state


# ---- the wire: FieldSets in raw frames (docs/protocol.md §5) ----------------------------------------

def put(desc, t, name, values, frames):
    """Fills FieldSet `desc` with one F64 field and appends its raw frame to `frames`."""
    desc.t_s = t
    frames.append(struct.pack(f"<{len(values)}d", *values))
    desc.fields.add(name=name, dtype=W.F64, components=1, count=len(values), frame=len(frames))  # frame 0: Envelope


def get(desc, frames):
    """(t_s, {name: (dtype, values)}) of a received FieldSet; frames[0] is the Envelope."""
    if desc.HasField("grid") and not (len(desc.grid.origin_m) == len(desc.grid.spacing_m) == len(desc.grid.dims) == 3):
        raise PeerError("coordinator", "a grid description needs 3 values each of origin, spacing and dims",
                        "docs/protocol.md, FieldSet", "fix the sending node")
    fields = {}
    for f in desc.fields:
        n = f.count * max(f.components, 1)
        if f.dtype not in (W.F64, W.I64):
            raise PeerError("coordinator", f"field '{f.name}' has no dtype", "a field is F64 or I64 (docs/protocol.md §5)",
                            "fix the sending node")
        if not 0 < f.frame < len(frames) or len(frames[f.frame]) != 8 * n:
            raise PeerError("coordinator", f"field '{f.name}' does not match its frame",
                            "a field's frame holds count x components 8-byte values (docs/protocol.md §5)",
                            "fix the sending node")
        fields[f.name] = (f.dtype, struct.unpack(f"<{n}{'d' if f.dtype == W.F64 else 'q'}", frames[f.frame]))
    return desc.t_s, fields


def alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


# ---- the node: command line, Hello, the command loop (docs/protocol.md §3, §6, §11) -----------------

def parse_args(argv):
    """--connect ENDPOINT --role dem|cfd in any order; the rest is this node's own (as NodeArgs::parse)."""
    endpoint, role, extra, i = None, None, [], 0
    while i < len(argv):
        a = argv[i]
        if a in ("--connect", "--role"):
            if i + 1 >= len(argv):
                return None, None, None, f"argument {a}: needs a value"
            if a == "--connect":
                endpoint = argv[i + 1]
            else:
                role = argv[i + 1]
            i += 2
            continue
        extra.append(a)
        i += 1
    if not endpoint or role not in ("dem", "cfd"):
        return None, None, None, "command line: missing or bad --connect or --role"
    return endpoint, role, extra, None


def main():
    global ROLE_NAME
    endpoint, role, extra, bad = parse_args(sys.argv[1:])
    if bad:
        log("error", f"{bad}\n  rule: node usage: --connect ENDPOINT --role dem|cfd [--fault=WRONG_PROTOCOL] "
                     "(the settings come over the protocol)\n"
                     "  fix:  the coordinator passes these; by hand, copy the command it prints for --attach")
        return 2
    ROLE_NAME = role
    ROLE = W.DEM if role == "dem" else W.CFD
    ctx = zmq.Context()
    sock = ctx.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 2000)                       # a last Error or Finished still goes out
    sock.setsockopt(zmq.SNDHWM, 0)                          # no high-water marks (§1)
    sock.setsockopt(zmq.RCVHWM, 0)
    mon = sock.get_monitor_socket(zmq.EVENT_HANDSHAKE_SUCCEEDED | zmq.EVENT_DISCONNECTED)
    seq = 0

    def send(env, frames=()):
        nonlocal seq
        seq += 1
        env.seq = seq
        sock.send_multipart([env.SerializeToString(), *frames])

    def error(e, req=None):
        """Error with the command's window and iteration (t_start_s, t_end_s stay 0, as the SDK's)."""
        if isinstance(e, NodeError):
            code, status, text = e.code, e.status, e.text()
        else:
            code, status, text = W.Error.SOLVER, 1, f"solver failure: {e}"
        log("error", text)
        env = W.Envelope(error=W.Error(code=code, message=text, role=ROLE))
        if req is not None:
            env.window, env.iteration = req.window, req.iteration
        send(env)
        return status

    def stop(status):               # the monitor goes before its socket, both before the context
        sock.disable_monitor()
        mon.close(linger=0)
        sock.close()
        ctx.term()
        return status

    try:
        sock.connect(endpoint)
    except zmq.ZMQError as e:
        log("error", f"--connect {endpoint}: {e}\n  rule: an endpoint is ipc://PATH or tcp://127.0.0.1:PORT\n"
                     "  fix:  copy the endpoint the coordinator prints")
        return stop(2)

    wrong_protocol = False
    for a in extra:
        if a == "--fault=WRONG_PROTOCOL":
            wrong_protocol = True
        else:                       # refused before Hello: the coordinator attributes it by Error.role
            return stop(error(ConfigError("command line", f"unknown argument '{a}'",
                                          f"{PROGRAM} takes --connect, --role and --fault=WRONG_PROTOCOL",
                                          "remove it from launch.args")))
    version = 99 if wrong_protocol else PROTOCOL
    send(W.Envelope(hello=W.Hello(role=ROLE, name=PROGRAM, version=VERSION, pid=os.getpid(),
                                  protocol_min=version, protocol_max=version,
                                  capabilities=W.Capabilities(checkpoint=True, deterministic=True))))

    node = Oscillator(role)
    poller = zmq.Poller()
    poller.register(sock, zmq.POLLIN)
    poller.register(mon, zmq.POLLIN)
    coordinator = int(os.environ.get("QS_COORDINATOR_PID", "0") or 0)   # set for a launched node only
    down_since, connected, slots = time.monotonic(), False, {}
    configured = initialized = False
    while True:
        ready = dict(poller.poll(1000))
        if mon in ready:
            while mon.poll(0):
                event = recv_monitor_message(mon)["event"]
                if event == zmq.EVENT_HANDSHAKE_SUCCEEDED:
                    down_since, connected = None, True
                elif event == zmq.EVENT_DISCONNECTED and down_since is None:
                    down_since = time.monotonic()
        if sock not in ready:
            lost = down_since is not None and time.monotonic() - down_since > (10 if connected else 60)
            if lost or (coordinator > 0 and not alive(coordinator)):
                log("error", "the coordinator is gone; stopping")
                return stop(3)
            continue
        frames = sock.recv_multipart()
        t_received = time.perf_counter()
        try:
            if frames[0][:1] == b"\0":
                raise PeerError("coordinator", "a shared-memory transport frame",
                                f"{PROGRAM} does not use QS_SHM_DIR, so the coordinator must send plain messages (§14)",
                                "run the coordinator with --no-shm")
            req = W.Envelope.FromString(frames[0])
        except Exception as e:      # undecodable: window 0
            return stop(error(e if isinstance(e, PeerError) else
                              PeerError("coordinator", f"cannot decode the Envelope ({e})",
                                        "frame 0 is a serialized quicksand.wire.v1.Envelope", "fix the sender")))
        kind = req.WhichOneof("body")
        body = "".join(w.capitalize() for w in kind.split("_")) if kind else "an Envelope without a body"
        order = None
        if kind == "configure" and configured:
            order = "after Configure: Configure comes once"
        elif not configured and kind not in ("configure", "shutdown"):
            order = "before Configure: Configure comes first"
        elif kind == "init" and initialized:
            order = "after Init: Init comes once"
        elif configured and not initialized and kind not in ("init", "shutdown"):
            order = "before Init: Init follows Configure"
        if order:
            return stop(error(PeerError("", f"{body} {order}"), req))
        rep = W.Envelope(window=req.window, iteration=req.iteration,
                         t_start_s=req.t_start_s, t_end_s=req.t_end_s)   # a reply echoes these
        out = []
        try:
            if kind == "configure":
                configured = True
                rep.configured.report.CopyFrom(node.configure(req.configure))
            elif kind == "init":
                initialized = True
                put(rep.ready.output, req.init.t_start_s, node.out_name, node.init(req.init), out)
            elif kind == "advance":
                a = req.advance
                inp = get(a.input, frames) if a.HasField("input") else None
                start = get(a.input_start, frames) if a.HasField("input_start") else None
                t0 = time.perf_counter()
                values = node.advance(req.window, req.t_start_s, req.t_end_s, a.substeps, inp, start)
                t1 = time.perf_counter()
                put(rep.advanced.output, req.t_end_s, node.out_name, values, out)
                d = rep.advanced.diagnostics
                d.values["x"] = node.x
                d.compute_s = t1 - t0
                d.serialize_s = (t0 - t_received) + (time.perf_counter() - t1)
            elif kind == "save_state":
                slots[req.save_state.slot] = node.save()
                rep.ready.SetInParent()
            elif kind == "restore_state":
                if req.restore_state.slot not in slots:
                    raise PeerError("", f"RestoreState of slot {req.restore_state.slot} which was never saved")
                node.restore(slots[req.restore_state.slot])
                rep.ready.SetInParent()
            elif kind == "write_output":
                rep.ready.SetInParent()                     # the oscillator writes no files
            elif kind == "shutdown" and req.shutdown.abort:
                log("error", f"the coordinator stopped the run: {req.shutdown.reason}")
                return stop(3)                              # no reply
            elif kind == "shutdown":
                rep.finished.SetInParent()
                if initialized:                             # `validate` shuts down before Init: no metrics
                    rep.finished.metrics.add(name="max_abs_error", value=node.err, reduce=W.Metric.MAX)
                    rep.finished.metrics.add(name="final_x", value=node.x, reduce=W.Metric.NONE)
                send(rep)
                return stop(0)
            else:
                raise PeerError("", f"unexpected {body} from the coordinator")
        except Exception as e:
            return stop(error(e, req))
        send(rep, out)


if __name__ == "__main__":
    sys.exit(main())
