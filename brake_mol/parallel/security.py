"""A Dask cluster that lets no one in.

A Dask scheduler runs whatever pickled code a client sends it: anyone who can reach its
port runs code as the user who started it. So brake_mol connects to a scheduler only

* on this machine (a loopback address: ``tcp://127.0.0.1:8786``, ``localhost``, ``[::1]``,
  ``inproc://``; a remote cluster reached through an SSH tunnel is one), or
* over TLS (``tls://``) with certificates (:func:`cluster_security`): the scheduler, its
  workers and the client each prove themselves with a certificate signed by a CA of the
  user's own (:func:`make_certificates`); a client without one is refused.

A plain ``tcp://`` address of another machine is refused in one line (:func:`check_address`).

Make the certificates once and start a TLS cluster (shell)::

    python -m brake_mol.parallel.security certs        # certs/ca.pem, node.pem, node.key
    dask scheduler --host 0.0.0.0 --protocol tls --tls-ca-file certs/ca.pem \\
        --tls-cert certs/node.pem --tls-key certs/node.key --scheduler-file sched.json
    dask worker --scheduler-file sched.json --nthreads 1 --tls-ca-file certs/ca.pem \\
        --tls-cert certs/node.pem --tls-key certs/node.key
    brake-mol sweep example3 p_star 20:500:200 --engine dask --scheduler sched.json --tls certs

(``bm.sweep(..., engine="dask", scheduler="sched.json", security=cluster_security("certs"))``
in Python). Copy ``certs/`` to the cluster's machines over SSH; keep ``node.key`` private.
Needs the ``[dask]`` extra (``cryptography`` makes the certificates).
"""

from __future__ import annotations

import ipaddress
import os
import socket
import sys
from pathlib import Path
from typing import Any

from brake_mol.errors import SceneError

__all__ = ["check_address", "cluster_security", "make_certificates", "is_loopback"]

#: The certificate files of :func:`make_certificates`.
FILES = {"ca": "ca.pem", "cert": "node.pem", "key": "node.key"}


def _host(address: str) -> tuple[str, str]:
    scheme, _, rest = address.partition("://")
    if not rest:
        scheme, rest = "tcp", address
    host = rest.rsplit(":", 1)[0] if rest.count(":") == 1 or rest.startswith("[") else rest
    if host.startswith("[") and "]" in host:
        host = host[1 : host.index("]")]
    return scheme.lower(), host


def is_loopback(address: str) -> bool:
    """Whether a scheduler address is on this machine only (loopback or in-process)."""
    scheme, host = _host(address)
    if scheme == "inproc":
        return True
    if host in ("localhost", ""):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return all(
                ipaddress.ip_address(a[4][0]).is_loopback for a in socket.getaddrinfo(host, None)
            )
        except (OSError, ValueError):
            return False


def check_address(address: str, security: Any, where: str = "scheduler") -> None:
    """Refuse, in one line, a scheduler that anyone on the network could use: plain TCP to
    another machine, or TLS without certificates."""
    scheme, host = _host(address)
    if scheme == "tls":
        if security is None:
            raise SceneError(
                f"{where} = {address!r}: a TLS scheduler needs certificates: pass security="
                "brake_mol.parallel.security.cluster_security(DIR) (CLI: --tls DIR)"
            )
        return
    if is_loopback(address):
        return
    raise SceneError(
        f"{where} = {address!r}: plain {scheme}:// to another machine ({host}): a Dask "
        "scheduler runs the code any client sends, so anyone who reaches that port runs code "
        "as you. Use a TLS cluster (tls://, security=cluster_security(DIR) or --tls DIR; "
        "python -m brake_mol.parallel.security DIR makes the certificates) or an SSH tunnel "
        "(ssh -N -L 8786:localhost:8786 HOST, then tcp://127.0.0.1:8786)"
    )


def make_certificates(folder: str | os.PathLike, days: int = 365) -> dict[str, Path]:
    """A certificate authority of one's own and a certificate signed by it for the
    scheduler, the workers and the client (``ca.pem``, ``node.pem``, ``node.key`` in
    ``folder``; the key readable by its owner only). Needs ``cryptography``."""
    import datetime

    from brake_mol.extras import need_extra

    need_extra("make_certificates", "cryptography")
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "brake_mol cluster CA")])
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "brake_mol node")]))
        .issuer_name(ca_name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    paths = {k: folder / v for k, v in FILES.items()}
    pem = serialization.Encoding.PEM
    paths["ca"].write_bytes(ca.public_bytes(pem))
    paths["cert"].write_bytes(cert.public_bytes(pem))
    fd = os.open(paths["key"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(
            key.private_bytes(pem, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
        )
    return paths


def cluster_security(folder: str | os.PathLike):
    """The ``distributed.security.Security`` of the certificates in ``folder``
    (:func:`make_certificates`) for the client, the scheduler and the workers; encryption
    required."""
    from brake_mol.extras import need_extra

    need_extra("cluster_security")
    from distributed.security import Security

    folder = Path(folder)
    paths = {k: folder / v for k, v in FILES.items()}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise SceneError(
            f"--tls / cluster_security: {folder}: no {', '.join(missing)}; make them with "
            f"python -m brake_mol.parallel.security {folder}"
        )
    ca, cert, key = (str(paths[k]) for k in ("ca", "cert", "key"))
    return Security(
        tls_ca_file=ca,
        tls_client_cert=cert,
        tls_client_key=key,
        tls_scheduler_cert=cert,
        tls_scheduler_key=key,
        tls_worker_cert=cert,
        tls_worker_key=key,
        require_encryption=True,
    )


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0].startswith("-"):
        print("usage: python -m brake_mol.parallel.security DIR", file=sys.stderr)
        return 2
    paths = make_certificates(args[0])
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    d = args[0]
    tls = f"--tls-ca-file {d}/ca.pem --tls-cert {d}/node.pem --tls-key {d}/node.key"
    print(
        f"scheduler: dask scheduler --host 0.0.0.0 --protocol tls {tls} --scheduler-file sched.json"
    )
    print(f"workers:   dask worker --scheduler-file sched.json --nthreads 1 {tls}")
    print(f"sweep:     brake-mol sweep ... --engine dask --scheduler sched.json --tls {d}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
