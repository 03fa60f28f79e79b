#!/usr/bin/env bash
# Generates a DDS-Security keystore for spikeservo with openssl: a project CA, one identity
# certificate per participant, and the CA-signed governance and permissions documents that the
# `spikeservo_secure*` DDS profiles load (docs/security.md).
#
#   deploy/security/make-certs.sh [--out DIR] [--force] [--days N] [--identity NAME ...]
#                                 [--learner-requests-episodes] [--operator-publishes-weights]
#
#   --out DIR        keystore directory (default run/security). Its private keys are secrets:
#                    the directory is created mode 0700 and nothing in it belongs in git. A
#                    directory that is not empty is refused (a new CA would invalidate every
#                    certificate made from the old one) unless --force is given.
#   --days N         validity of the certificates and permissions (default 365)
#   --identity NAME  an extra identity with a certificate but NO grant in the permissions
#                    document (tests use it for an authenticated participant without rights)
#   --learner-requests-episodes   also let snn_learner publish EpisodeRequest (needed to train
#                    under the secure profile; off by default: only the operator CLI may)
#   --operator-publishes-weights  also let the operator CLI publish SnnWeights (needed for
#                    `spikeservo evaluate` and `weights publish`; off by default: only the learner may)
#
# Layout of DIR: ca.cert.pem ca.key.pem governance.xml governance.p7s permissions.xml
# permissions.p7s <identity>.cert.pem <identity>.key.pem. The services read it through
# SPIKESERVO_SECURITY_DIR and pick their identity by node name.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(cd "$here/../.." && pwd)/run/security
days=365
extra_identities=()
learner_requests=false
operator_weights=false
force=false
die() { echo "make-certs.sh: $*" >&2; exit 1; }
value() { [ $# -ge 2 ] && [ -n "$2" ] || die "$1 needs a value (see --help)"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --out) value "$@"; out=$2; shift 2 ;;
    --days) value "$@"; days=$2; shift 2 ;;
    --identity) value "$@"; extra_identities+=("$2"); shift 2 ;;
    --force) force=true; shift ;;
    --learner-requests-episodes) learner_requests=true; shift ;;
    --operator-publishes-weights) operator_weights=true; shift ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
command -v openssl >/dev/null || die "openssl is not installed (deploy/setup.sh installs it)"
[[ "$days" =~ ^[1-9][0-9]*$ ]] || die "--days must be a positive whole number, not '$days'"

# Who may publish what comes from the topic table (`spikeservo topics --json`: each topic's
# granted publishers), so that it cannot drift from the code. Every authenticated participant may
# subscribe to every spikeservo topic (observing is harmless); publishing is granted per identity,
# and everything else is denied. A worker topic is granted both without a namespace and under
# any worker namespace (rt/<ns>/spikeservo/...).
source "$here/../lib.sh"
spikeservo_bin=$build_dir/bin/spikeservo
[ -x "$spikeservo_bin" ] || die "$spikeservo_bin is not built: the grants come from its topic table (run deploy/build.sh)"
topics_json=$("$spikeservo_bin" topics --json --log-level error) || die "$spikeservo_bin topics --json failed"
declare -A publish=()
while read -r id pattern; do
  publish[$id]+=" $pattern"
done < <(python3 -c '
import json, sys
for t in json.loads(sys.argv[1]):
    patterns = ["rt/" + t["name"]] + (["rt/*/" + t["name"]] if t["scope"] == "worker" else [])
    for who in t["publishers"]:
        for p in patterns:
            print(who, p)
' "$topics_json")
[ -n "${publish[physics]:-}" ] || die "the topic table from $spikeservo_bin grants physics nothing"
t=rt/spikeservo
$learner_requests && publish[snn_learner]+=" $t/episode_request rt/*/spikeservo/episode_request"
$operator_weights && publish[cli]+=" $t/snn_weights"
granted=(physics camera expert snn_inference snn_learner viewer cli)
for id in "${extra_identities[@]}"; do
  [[ "$id" =~ ^[a-z0-9_]+$ ]] || die "identity names are [a-z0-9_]+, not '$id'"
  [[ " ${granted[*]} ca governance permissions " != *" $id "* ]] ||
    die "--identity $id would replace a file of the keystore (it names a granted identity or a document)"
done

umask 077
if [ -e "$out" ]; then
  [ -d "$out" ] || die "$out exists and is not a directory"
  if [ -n "$(ls -A "$out")" ] && ! $force; then
    die "$out is not empty: a new CA would invalidate the certificates made from the old one (--force replaces it)"
  fi
else
  mkdir -p "$out"
  chmod 700 "$out"
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# openssl's chatter goes to a file, shown only when the command fails.
run() { "$@" 2>"$tmp/openssl.err" || { cat "$tmp/openssl.err" >&2; die "failed: $*"; }; }
subject() { echo "/O=spikeservo/CN=$1"; }

# ECDSA P-256 with SHA-256: the signature scheme PKI-DH supports besides RSA-2048.
new_key() { run openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1"; }

new_key "$out/ca.key.pem"
run openssl req -x509 -new -key "$out/ca.key.pem" -sha256 -days "$days" -subj "$(subject spikeservo_ca)" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
  -out "$out/ca.cert.pem"

for id in "${granted[@]}" "${extra_identities[@]}"; do
  new_key "$out/$id.key.pem"
  run openssl req -new -key "$out/$id.key.pem" -subj "$(subject "$id")" -out "$tmp/$id.csr"
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$tmp/ext"
  run openssl x509 -req -in "$tmp/$id.csr" -CA "$out/ca.cert.pem" -CAkey "$out/ca.key.pem" -set_serial "0x$(openssl rand -hex 8)" \
    -days "$days" -sha256 -extfile "$tmp/ext" -out "$out/$id.cert.pem"
done

not_before=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
domains='<domains><id_range><min>0</min><max>232</max></id_range></domains>'

# (The CA signs the documents itself, so its key usage includes digitalSignature: S/MIME
# verification refuses a signer without it.)
# Governance: nobody joins unauthenticated; discovery and liveliness are encrypted; Command and
# SnnWeights are encrypted (payload and submessage); the other topics are signed, so a sample
# cannot be forged or altered in flight, and every topic's readers and writers need a grant.
topic_rule() {  # expression, metadata protection, data protection
  cat <<RULE
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$2</metadata_protection_kind>
          <data_protection_kind>$3</data_protection_kind>
        </topic_rule>
RULE
}
{
  cat <<HEAD
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $domains
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
HEAD
  topic_rule "rt/*spikeservo/command" ENCRYPT ENCRYPT
  topic_rule "rt/*spikeservo/snn_weights" ENCRYPT ENCRYPT
  topic_rule "rt/*spikeservo/*" SIGN SIGN
  cat <<TAIL
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
TAIL
} > "$out/governance.xml"

{
  cat <<HEAD
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="omg_shared_ca_permissions.xsd">
  <permissions>
HEAD
  for id in "${granted[@]}"; do
    echo "    <grant name=\"$id\">"
    echo "      <subject_name>CN=$id,O=spikeservo</subject_name>"
    echo "      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>"
    echo "      <allow_rule>"
    echo "        $domains"
    echo "        <publish><topics>"
    for topic in ${publish[$id]:-}; do echo "          <topic>$topic</topic>"; done
    echo "        </topics></publish>"
    echo "        <subscribe><topics><topic>rt/*spikeservo/*</topic></topics></subscribe>"
    echo "      </allow_rule>"
    echo "      <default>DENY</default>"
    echo "    </grant>"
  done
  cat <<TAIL
  </permissions>
</dds>
TAIL
} > "$out/permissions.xml"

for doc in governance permissions; do
  run openssl smime -sign -text -in "$out/$doc.xml" -out "$out/$doc.p7s" \
    -signer "$out/ca.cert.pem" -inkey "$out/ca.key.pem"
done
chmod 600 "$out"/*.key.pem
echo "make-certs.sh: keystore in $out (identities: ${granted[*]} ${extra_identities[*]})"
