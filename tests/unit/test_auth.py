"""Gateway grants: loading, matching, and secrets that stay secret (in reprs, in settings errors)."""

import json
import os
import subprocess
import sys

import pytest

from liftnav.tokens import TokenGrant, load_grants
from services.gateway.auth import Authorizer

TOKEN = "a-long-enough-token-0123"


def test_grants_load_from_a_file_and_match_only_their_own_token(tmp_path):
    path = tmp_path / "tokens.json"
    path.write_text(json.dumps([{"name": "ops", "token": TOKEN, "scope": "write", "robots": ["robot2"]}]))
    grants = load_grants(path)
    authorizer = Authorizer(grants)
    principal = authorizer.principal(TOKEN)
    assert principal.name == "ops" and principal.scope == "write"
    assert principal.may_touch("robot2") and not principal.may_touch("robot1")
    assert authorizer.principal(TOKEN + "x") is None and authorizer.principal("") is None
    assert TOKEN not in repr(grants) and TOKEN not in str(grants[0])


def test_a_gateway_without_grants_or_with_a_broken_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="GATEWAY_TOKENS"):
        Authorizer([])
    Authorizer([], enabled=False)  # GATEWAY_AUTH_DISABLED
    broken = tmp_path / "tokens.json"
    broken.write_text("{not json")
    with pytest.raises(ValueError, match="tokens.json"):
        load_grants(broken)
    with pytest.raises(ValueError):
        TokenGrant(name="ops", token="short")


def test_an_invalid_token_setting_stops_the_gateway_without_printing_it():
    secret = "short-secret"
    env = dict(os.environ, GATEWAY_TOKENS=json.dumps([{"name": "ops", "token": secret}]))
    result = subprocess.run(
        [sys.executable, "-m", "services.gateway"], env=env, capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2
    assert "tokens.0.token" in result.stderr and secret not in result.stderr + result.stdout
