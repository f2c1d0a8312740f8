"""Who may reach the stack over Zenoh: user/password, mutual TLS, and who may put what.

The robot file's ``transport.auth`` and ``transport.access`` (see docs/transport.md):

* ``auth.users_file`` — Zenoh's usrpwd dictionary (``user:password`` lines): a peer that
  connects without a user and password listed there is refused at the handshake;
* ``auth.user`` / ``auth.password_file`` — the credentials this process presents when it
  connects (``bar policy run`` and ``bar mode`` read the same robot file);
* ``auth.tls`` — a CA, this side's certificate and key: endpoints are ``tls/...`` and
  both sides must show a certificate signed by that CA (mutual TLS);
* ``access`` — Zenoh's access control, default deny for what comes in: each entry names a
  peer (``user`` or ``cert_common_name``) and the topics it may ``put`` and services it may
  ``call``. Every peer that got through the handshake may still subscribe to what the
  stack publishes and declare liveliness; nothing else it sends is let in.

Paths are relative to the current directory unless absolute.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import Field, model_validator

from bar.spec import StrictSpec


class TlsSpec(StrictSpec):
    """``transport.auth.tls`` — mutual TLS with certificates signed by one CA."""

    ca: str = Field(description="PEM of the CA whose certificates are trusted.")
    certificate: str = Field(description="PEM certificate this side presents.")
    private_key: str = Field(description="PEM private key of that certificate.")
    verify_name: bool = Field(default=True,
                              description="A connecting side checks the listener's name "
                                          "(the endpoint's host) against its certificate.")


class AuthSpec(StrictSpec):
    """``transport.auth`` — credentials this side demands and presents."""

    users_file: str | None = Field(default=None,
                                   description="Zenoh usrpwd dictionary, user:password a "
                                               "line: who may connect to this side.")
    user: str | None = Field(default=None, min_length=1,
                             description="User this side presents when it connects.")
    password_file: str | None = Field(default=None,
                                      description="File whose first line is that user's "
                                                  "password.")
    tls: TlsSpec | None = None

    @model_validator(mode="after")
    def _pairs(self) -> AuthSpec:
        if (self.user is None) != (self.password_file is None):
            raise ValueError("auth.user and auth.password_file go together")
        return self


class AccessRule(StrictSpec):
    """One ``transport.access`` entry: a peer and what it may send in."""

    user: str | None = Field(default=None, min_length=1)
    cert_common_name: str | None = Field(default=None, min_length=1)
    put: list[str] = Field(default_factory=list, description="Topics it may publish.")
    call: list[str] = Field(default_factory=list,
                            description="Services it may call, e.g. /bar/mode/damp.")

    @model_validator(mode="after")
    def _one_subject(self) -> AccessRule:
        if (self.user is None) == (self.cert_common_name is None):
            raise ValueError("an access entry names exactly one of user, cert_common_name")
        return self


_ANY_PEER = ["declare_subscriber", "declare_queryable", "declare_liveliness_subscriber",
             "liveliness_token", "liveliness_query", "reply"]
"""What every authenticated peer may send: interest in topics, liveliness, replies."""


def _read_secret(path: str, what: str) -> str:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ValueError(f"{what} {path}: {exc.strerror or exc}") from None
    lines = text.splitlines()
    if not lines or not lines[0]:
        raise ValueError(f"{what} {path} is empty")
    return lines[0]


def _readable(path: str, what: str) -> str:
    if not Path(path).is_file():
        raise ValueError(f"{what} {path} is not a readable file")
    return path


def apply_auth(config: Any, auth: AuthSpec | None) -> None:
    """Insert ``auth`` into a Zenoh config; ValueError naming a missing file."""
    if auth is None:
        return
    usrpwd: dict[str, str] = {}
    if auth.users_file is not None:
        usrpwd["dictionary_file"] = _readable(auth.users_file, "auth.users_file")
    if auth.user is not None and auth.password_file is not None:
        usrpwd["user"] = auth.user
        usrpwd["password"] = _read_secret(auth.password_file, "auth.password_file")
    if usrpwd:
        config.insert_json5("transport/auth/usrpwd", json.dumps(usrpwd))
    tls = auth.tls
    if tls is not None:
        ca = _readable(tls.ca, "auth.tls.ca")
        cert = _readable(tls.certificate, "auth.tls.certificate")
        key = _readable(tls.private_key, "auth.tls.private_key")
        config.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": ca,
            "listen_certificate": cert, "listen_private_key": key,
            "connect_certificate": cert, "connect_private_key": key,
            "enable_mtls": True, "verify_name_on_connect": tls.verify_name,
        }))


def access_control(rules: list[AccessRule], put_key: Any, call_key: Any) -> dict[str, Any]:
    """Zenoh's ``access_control`` section for ``rules`` (``put_key(topic)`` → key)."""
    acl_rules: list[dict[str, Any]] = [
        {"id": "any_peer", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": _ANY_PEER, "key_exprs": ["**"]},
        # What this side sends out (its publications, its own calls) is never held back.
        {"id": "outbound", "permission": "allow", "flows": ["egress"],
         "messages": ["put", "delete", "query"], "key_exprs": ["**"]},
    ]
    subjects: list[dict[str, Any]] = [{"id": "any_peer"}]
    policies: list[dict[str, Any]] = [{"rules": ["any_peer", "outbound"],
                                       "subjects": ["any_peer"]}]
    for i, rule in enumerate(rules):
        subject: dict[str, Any] = {"id": f"peer{i}"}
        if rule.user is not None:
            subject["usernames"] = [rule.user]
        else:
            subject["cert_common_names"] = [rule.cert_common_name]
        subjects.append(subject)
        ids = []
        if rule.put:
            acl_rules.append({"id": f"put{i}", "permission": "allow", "flows": ["ingress"],
                              "messages": ["put"],
                              "key_exprs": [put_key(t) for t in rule.put]})
            ids.append(f"put{i}")
        if rule.call:
            acl_rules.append({"id": f"call{i}", "permission": "allow", "flows": ["ingress"],
                              "messages": ["query"],
                              "key_exprs": [call_key(s) for s in rule.call]})
            ids.append(f"call{i}")
        if ids:
            policies.append({"rules": ids, "subjects": [f"peer{i}"]})
    return {"enabled": True, "default_permission": "deny", "rules": acl_rules,
            "subjects": subjects, "policies": policies}
