#!/usr/bin/env bash
# Copies out of a keystore made by make-certs.sh only what one host needs, for copying to that
# host (docs/deployment.md, "Secure, on real machines"):
#
#   deploy/security/host-keystore.sh [--from DIR] --out DIR IDENTITY...
#
#   --from DIR   the full keystore (default run/security)
#   --out DIR    the host's keystore, created mode 0700; a directory that is not empty is refused
#                (old files, such as another host's keys, would stay in it)
#   IDENTITY     each identity that runs on the host: its services' node names (physics, camera,
#                expert, snn_inference, snn_learner) and `cli` where the operator works
#
# The host gets ca.cert.pem, governance.p7s, permissions.p7s and, per identity, <identity>.cert.pem
# and <identity>.key.pem. Never the CA's private key (ca.key.pem: it mints identities and
# grants), never another host's private keys. Point SPIKESERVO_SECURITY_DIR at the copy there.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
from=$(cd "$here/../.." && pwd)/run/security
out=
identities=()
die() { echo "host-keystore.sh: $*" >&2; exit 1; }
value() { [ $# -ge 2 ] && [ -n "$2" ] || die "$1 needs a value (see --help)"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --from) value "$@"; from=$2; shift 2 ;;
    --out) value "$@"; out=$2; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) identities+=("$1"); shift ;;
  esac
done
[ -n "$out" ] || die "--out DIR is required (see --help)"
[ ${#identities[@]} -gt 0 ] || die "name the identities that run on this host, e.g. physics cli (see --help)"
[ -d "$from" ] || die "no keystore at $from (make one with deploy/security/make-certs.sh)"
files=(ca.cert.pem governance.p7s permissions.p7s)
for id in "${identities[@]}"; do
  [[ "$id" =~ ^[a-z0-9_]+$ ]] || die "identity names are [a-z0-9_]+, not '$id'"
  [ "$id" != ca ] || die "'ca' is not an identity: the CA's private key never leaves the machine that made the keystore"
  files+=("$id.cert.pem" "$id.key.pem")
done
for f in "${files[@]}"; do
  [ -f "$from/$f" ] || die "$from has no $f (is '${f%%.*}' an identity of this keystore? make-certs.sh --identity adds one)"
done
[ "$(realpath -m "$out")" != "$(realpath "$from")" ] || die "--out must not be the keystore itself"

umask 077
if [ -e "$out" ]; then
  [ -d "$out" ] || die "$out exists and is not a directory"
  [ -z "$(ls -A "$out")" ] || die "$out is not empty: give a new or empty directory"
else
  mkdir -p "$out"
fi
chmod 700 "$out"
for f in "${files[@]}"; do cp "$from/$f" "$out/$f"; done
chmod 600 "$out"/*.key.pem
echo "host-keystore.sh: $out holds ${files[*]}"
