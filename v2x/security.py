"""Who may talk on a run's Zenoh keys: per-run credentials, ACLs, secure configs, certificates.

Everything here configures Zenoh's own mechanisms (usrpwd authentication, TLS / mTLS, the
`access_control` section); nothing is home-made cryptography. The identity of ego E's planner is
the username or certificate common name `planner-E` (`planner_identity`); the co-simulator's
session enforces the ACL (`run_acl`) on what its peers may put, declare and receive:

| subject | may put | may declare | receives |
|---|---|---|---|
| `planner-E` | `ego/E/trajectory` | token `planner/E`; subscribers on `ego/E/request`, `v2x/**`, `map/update` | `ego/E/request`, `v2x/**`, `map/update` |
| monitors | nothing | subscribers and liveliness subscribers on `events/RUN/**` | everything of the run |

Anything else is denied (Zenoh's `default_permission: deny`); a peer with no identity (no
credentials) is no subject at all and gets nothing.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import secrets
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .transport import Keys, TransportError, ZenohSecurity, private_file


def planner_identity(ego: str) -> str:
    """Username (usrpwd) and certificate common name of ego `ego`'s planner."""
    return f"planner-{ego}"


def run_acl(keys: Keys, egos, monitors=(), trusted=()) -> str:
    """The JSON5 `access_control` section for the co-simulator's session of one run.

    :param egos: ego ids; ego E's planner is the subject `planner_identity(E)` (username or
        certificate common name)
    :param monitors: usernames / common names allowed to read everything of the run, put nothing
    :param trusted: identities allowed everything on the run's keys: the co-simulator's own, for
        the ACL of a router (a router enforces on every face, the co-simulator's included)
    """
    rules, subjects, policies = [], [], []
    shared = [keys.v2x_all(), keys.map_update()]
    for i, ego in enumerate(egos):
        ident = planner_identity(ego)
        rid = f"e{i}"
        rules += [
            _rule(f"{rid}-in-put", ["put"], "ingress", [keys.trajectory(ego)]),
            _rule(f"{rid}-in-token", ["liveliness_token"], "ingress", [keys.planner(ego)]),
            _rule(f"{rid}-in-reply", ["reply"], "ingress", [keys.planner(ego)]),
            _rule(f"{rid}-in-sub", ["declare_subscriber"], "ingress", [keys.request(ego), *shared]),
            _rule(f"{rid}-out-put", ["put"], "egress", [keys.request(ego), *shared]),
            _rule(f"{rid}-out-sub", ["declare_subscriber"], "egress", [keys.trajectory(ego)]),
            _rule(
                f"{rid}-out-live",
                ["declare_liveliness_subscriber", "liveliness_query"],
                "egress",
                [keys.planners(), keys.planner(ego)],
            ),
        ]
        subjects += [
            {"id": f"{rid}-user", "usernames": [ident]},
            {"id": f"{rid}-cn", "cert_common_names": [ident]},
        ]
        policies.append(
            {"rules": [r["id"] for r in rules if r["id"].startswith(rid + "-")],
             "subjects": [f"{rid}-user", f"{rid}-cn"]}
        )  # fmt: skip
    if monitors:
        everything = [f"{keys.base}/**"]
        rules += [
            _rule(
                "mon-in",
                ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
                "ingress",
                everything,
            ),
            _rule("mon-out", ["put", "liveliness_token", "reply"], "egress", everything),
        ]
        subjects += [
            {"id": "mon-user", "usernames": list(monitors)},
            {"id": "mon-cn", "cert_common_names": list(monitors)},
        ]
        policies.append({"rules": ["mon-in", "mon-out"], "subjects": ["mon-user", "mon-cn"]})
    if trusted:
        every = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                 "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]  # fmt: skip
        rules.append(
            {"id": "trusted", "messages": every, "flows": ["ingress", "egress"],
             "permission": "allow", "key_exprs": [f"{keys.base}/**"]}
        )  # fmt: skip
        subjects += [
            {"id": "trusted-user", "usernames": list(trusted)},
            {"id": "trusted-cn", "cert_common_names": list(trusted)},
        ]
        policies.append({"rules": ["trusted"], "subjects": ["trusted-user", "trusted-cn"]})
    return json.dumps(
        {
            "enabled": True,
            "default_permission": "deny",
            "rules": rules,
            "subjects": subjects,
            "policies": policies,
        }
    )


def _rule(rid: str, messages: list[str], flow: str, key_exprs: list[str]) -> dict:
    return {
        "id": rid,
        "messages": messages,
        "flows": [flow],
        "permission": "allow",
        "key_exprs": key_exprs,
    }


@dataclass(frozen=True)
class RunCredentials:
    """Usrpwd credentials made for one run's spawned planners (random 32-byte passwords).

    `directory` (mode 0700, under the system temp dir) holds `users.txt`, the dictionary the
    co-simulator's listener accepts, and `planner-EGO.json` per ego, `{"user", "password"}`,
    the file passed to that planner process (`cosim planner serve --credentials`); all files
    mode 0600. Remove it with `remove()` at the end of the run."""

    directory: Path
    dictionary_file: Path
    files: dict[str, Path]

    @classmethod
    def make(
        cls, egos, extra_dictionary: Path | None = None, directory: Path | None = None
    ) -> "RunCredentials":
        """:param extra_dictionary: a user's own dictionary, kept in the one the run accepts
        :param directory: a private folder within which to make the credentials' own
            (default: the system temp dir)"""
        directory = Path(tempfile.mkdtemp(prefix="cosim-creds-", dir=directory))  # mode 0700
        lines, files = [], {}
        if extra_dictionary is not None:
            lines += [l for l in _read(extra_dictionary, "dictionary").splitlines() if l.strip()]
        for ego in egos:
            user, password = planner_identity(ego), secrets.token_urlsafe(32)
            lines.append(f"{user}:{password}")
            files[ego] = private_file(
                directory / f"{user}.json", json.dumps({"user": user, "password": password})
            )
        dictionary = private_file(directory / "users.txt", "\n".join(lines) + "\n")
        return cls(directory, dictionary, files)

    def remove(self) -> None:
        for p in (*self.files.values(), self.dictionary_file):
            p.unlink(missing_ok=True)
        try:
            self.directory.rmdir()
        except OSError:
            pass


def _read(path: Path, what: str) -> str:
    try:
        return Path(path).read_text()
    except OSError as exc:
        raise TransportError(f"cannot read the {what} '{path}': {exc.strerror}") from None


def load_credentials(path: Path) -> tuple[str, str]:
    """`(user, password)` from a credentials file `{"user": ..., "password": ...}`."""
    try:
        data = json.loads(_read(path, "credentials file"))
        return str(data["user"]), str(data["password"])
    except (ValueError, KeyError, TypeError):
        raise TransportError(
            f'credentials file \'{path}\' is not {{"user": ..., "password": ...}}'
        ) from None


def for_run(sec: ZenohSecurity, keys: Keys, egos, *, planners_spawned: bool = False):
    """The co-simulator's settings for one run: `sec` with its ACL (the `acl_file`, else
    `run_acl` of the run's egos and `sec.monitors`) and, with `planners_spawned`, per-run
    credentials for the planner processes (returned, else None; `remove()` them at the end)."""
    from dataclasses import replace

    if sec.acl_file is not None:
        text, source = _read(sec.acl_file, "ACL file"), f"ACL file '{sec.acl_file}'"
    else:
        text, source = run_acl(keys, egos, sec.monitors), "the generated ACL"
    creds = None
    if planners_spawned:
        creds = RunCredentials.make(egos, extra_dictionary=sec.dictionary_file)
        sec = replace(sec, dictionary_file=creds.dictionary_file)
    return replace(sec, access_control=text, access_control_source=source), creds


_SECURE_KEYS = {"user", "password", "password_file", "dictionary_file", "root_ca", "cert", "key",
                "mtls", "acl_file", "monitors"}  # fmt: skip


def load_secure_config(path: Path) -> ZenohSecurity:
    """Read a `--secure` file; TransportError naming the file on any problem."""
    path = Path(path)
    try:
        data = tomllib.loads(_read(path, "secure config"))
    except tomllib.TOMLDecodeError as exc:
        raise TransportError(f"secure config '{path}' does not parse: {exc}") from None
    unknown = set(data) - _SECURE_KEYS
    if unknown:
        raise TransportError(
            f"secure config '{path}': unknown key(s) {', '.join(sorted(unknown))} "
            f"(allowed: {', '.join(sorted(_SECURE_KEYS))})"
        )

    def rel(key: str) -> Path | None:
        return None if data.get(key) is None else (path.parent / str(data[key]))

    password = data.get("password")
    if data.get("password_file") is not None:
        password = _read(rel("password_file"), "password file").strip()
    if (data.get("cert") is None) != (data.get("key") is None):
        raise TransportError(f"secure config '{path}': give both cert and key, or neither")
    sec = ZenohSecurity(
        user=data.get("user"),
        password=password,
        dictionary_file=rel("dictionary_file"),
        root_ca=rel("root_ca"),
        cert=rel("cert"),
        key=rel("key"),
        mtls=bool(data.get("mtls", False)),
        acl_file=rel("acl_file"),
        monitors=tuple(str(m) for m in data.get("monitors", ())),
        config_file=path.resolve(),
    )
    if sec.mtls and sec.root_ca is None:
        raise TransportError(f"secure config '{path}': mtls needs root_ca")
    if sec.acl_file is not None:
        _read(sec.acl_file, "ACL file")
    return sec


def check_listen(settings, insecure: bool = False) -> str | None:
    """Refuse (TransportError) to listen off loopback without authentication; with
    `insecure`, return the warning to print instead. None: nothing to say."""
    from .transport import is_loopback_endpoint

    open_eps = [ep for ep in settings.listen if not is_loopback_endpoint(ep)]
    sec = settings.security
    if not open_eps or (sec is not None and sec.authenticates):
        return None
    if not insecure:
        raise TransportError(
            f"refusing to listen on {', '.join(open_eps)} without authentication: anyone on "
            "that network could drive the egos (give --secure CONFIG, or --insecure)"
        )
    return (
        f"listening on {', '.join(open_eps)} without authentication (--insecure): anyone on "
        "that network can read the run and answer its requests"
    )


def make_certs(
    directory: Path,
    names,
    hosts=("localhost", "127.0.0.1"),
    days: int = 365,
) -> dict[str, tuple[Path, Path]]:
    """A CA (`ca.pem`, `ca.key`) and one certificate + key per name (`NAME.pem`, `NAME.key`,
    CN = NAME, subject alternative names `hosts`) signed by it, with the `cryptography`
    package (ECDSA P-256, SHA-256). Keys are written mode 0600. Returns name -> (cert, key)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.timezone.utc)

    def key_pem(k) -> str:
        return k.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        ).decode()

    def cert_pem(c) -> bytes:
        return c.public_bytes(serialization.Encoding.PEM)

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "cosim run CA")])
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(False, False, False, False, False, True, True, False, False),
            critical=True,
        )
        .sign(ca_key, hashes.SHA256())
    )
    (directory / "ca.pem").write_bytes(cert_pem(ca))
    private_file(directory / "ca.key", key_pem(ca_key))
    sans: list[x509.GeneralName] = []
    for h in hosts:
        try:
            sans.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            sans.append(x509.DNSName(h))
    out = {}
    for name in names:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (
            x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
            .issuer_name(ca_name)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.SubjectAlternativeName(sans), critical=False)
            .add_extension(
                x509.ExtendedKeyUsage(
                    [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
                ),
                critical=False,
            )
            .sign(ca_key, hashes.SHA256())
        )
        (directory / f"{name}.pem").write_bytes(cert_pem(cert))
        private_file(directory / f"{name}.key", key_pem(key))
        out[name] = (directory / f"{name}.pem", directory / f"{name}.key")
    return out


def write_setup(
    directory: Path,
    egos,
    monitors=("monitor",),
    hosts=("localhost", "127.0.0.1"),
    run: str | None = None,
):
    """`cosim certs DIR`: certificates for the co-simulator, each ego's planner and the
    monitors, a usrpwd dictionary with random passwords, and one `--secure` TOML per identity
    (`cosim.toml` listens with mTLS + usrpwd; `planner-EGO.toml`, `monitor.toml` connect).
    With `run`, also `acl-RUN.json5`: the run's ACL for a router (`cosim` trusted).
    Returns the paths written besides certificates, keys and passwords."""
    directory = Path(directory)
    names = ["cosim", *(planner_identity(e) for e in egos), *monitors]
    make_certs(directory, names, hosts)
    lines = []
    for name in names:
        password = secrets.token_urlsafe(24)
        private_file(directory / f"{name}.pw", password + "\n")
        lines.append(f"{name}:{password}")
    private_file(directory / "users.txt", "\n".join(lines) + "\n")
    tomls = []
    for name in names:
        body = [
            f'user = "{name}"',
            f'password_file = "{name}.pw"',
            'root_ca = "ca.pem"',
            f'cert = "{name}.pem"',
            f'key = "{name}.key"',
            "mtls = true",
        ]
        if name == "cosim":
            body += [
                'dictionary_file = "users.txt"',
                f"monitors = {json.dumps(list(monitors))}",
            ]
        tomls.append(private_file(directory / f"{name}.toml", "\n".join(body) + "\n"))
    if run is not None:
        acl = run_acl(Keys(run), egos, monitors, trusted=["cosim"])
        tomls.append(private_file(directory / f"acl-{run}.json5", acl + "\n"))
    return tomls
