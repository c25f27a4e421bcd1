"""Storage URIs as text: joining path parts before the query, and redacting credentials.

Pure string functions (no pyarrow, no Ray), so analysis can use them too.
"""

from __future__ import annotations

import re

# user info (s3://KEY:SECRET@bucket/…): everything between "://" and the token's last "@" before its query.
# Greedy on purpose: a raw "/" in a secret (unencoded, as AWS secrets often hold) must not end the match.
_USERINFO = re.compile(r"(\b[A-Za-z][A-Za-z0-9+.-]*://)[^\s?#]*@")
# pyarrow's S3 options that carry a credential (pyarrow.fs.S3FileSystem.from_uri reads them from the query).
_SECRET_QUERY = re.compile(r"([?&](?:access_key|secret_key|session_token)=)[^&#\s]*", re.IGNORECASE)
REDACTED = "***"


def is_uri(uri_or_path: str) -> bool:
    """A storage URI (s3://…, gs://…, file://…) rather than a local path: the one test every caller shares."""
    return "://" in uri_or_path


def split_query(uri_or_path: str) -> tuple[str, str]:
    """'s3://b/p?x=1' → ('s3://b/p', '?x=1'); a local path (no "://") has no query: '?' is a file-name character."""
    if not is_uri(uri_or_path):
        return uri_or_path, ""
    base, sep, query = uri_or_path.partition("?")
    return base, sep + query


def join(uri_or_path: str, *parts: str) -> str:
    """Append path parts to a local path or a URI's path, before its query:
    join('s3://b/sweeps?endpoint_override=h:5077&scheme=http', 'x') → 's3://b/sweeps/x?endpoint_override=h:5077&scheme=http'."""
    base, query = split_query(uri_or_path)
    return "/".join([base.rstrip("/"), *parts]) + query


def redact(text: str) -> str:
    """Any text (a URI, an error message) with the credentials of its URIs replaced by ***: user info
    (s3://***@bucket/…) and the access_key / secret_key / session_token query values. Text without
    them comes back unchanged."""
    return _SECRET_QUERY.sub(rf"\1{REDACTED}", _USERINFO.sub(rf"\1{REDACTED}@", text))


def has_credentials(uri: str) -> bool:
    return redact(uri) != uri
