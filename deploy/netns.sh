#!/usr/bin/env bash
# Network namespaces that stand in for separate hosts on one machine (needs root, iproute2).
#
#   deploy/netns.sh up PREFIX HOST...   creates namespace PREFIX-HOST for each HOST, each with one
#                                       veth link to a bridge in namespace PREFIX-hub; HOST number
#                                       i (from 1) gets 10.231.0.i/24. Prints "HOST ADDRESS" lines.
#   deploy/netns.sh down PREFIX         deletes every namespace PREFIX-* (and with them the links)
#   deploy/netns.sh addr PREFIX HOST    prints HOST's address
#
# The namespaces have no route and no link to anything but each other: traffic between the
# "hosts" cannot reach this machine's own network or any other address. Every namespace's
# loopback is up (a Fast DDS participant also talks to itself).
set -euo pipefail
die() { echo "netns.sh: $*" >&2; exit 1; }
subnet=10.231.0
[ $# -ge 2 ] || die "usage: netns.sh up PREFIX HOST... | down PREFIX | addr PREFIX HOST"
action=$1 prefix=$2
shift 2
[[ "$prefix" =~ ^[a-zA-Z0-9_]+$ ]] || die "PREFIX must be [a-zA-Z0-9_]+, not '$prefix'"

namespaces() { ip netns list | awk '{print $1}' | grep -E "^${prefix}-" || true; }

case "$action" in
  up)
    [ $# -ge 1 ] && [ $# -le 250 ] || die "give 1 to 250 hosts"
    command -v ip >/dev/null || die "ip (iproute2) is not installed"
    [ "$(id -u)" -eq 0 ] || die "creating network namespaces needs root"
    for host in "$@"; do
      [[ "$host" =~ ^[a-zA-Z0-9_]+$ ]] && [ "$host" != hub ] || die "HOST must be [a-zA-Z0-9_]+ and not 'hub', not '$host'"
    done
    [ -z "$(namespaces)" ] || die "namespaces ${prefix}-* exist already (deploy/netns.sh down $prefix)"
    # Whatever fails half-way, nothing of this set is left behind.
    done_ok=false
    trap '$done_ok || for ns in $(namespaces); do ip netns delete "$ns" 2>/dev/null || true; done' EXIT
    hub="$prefix-hub"
    ip netns add "$hub"
    ip -n "$hub" link add br0 type bridge
    ip -n "$hub" link set br0 up
    i=0
    for host in "$@"; do
      i=$((i + 1))
      ns="$prefix-$host"
      ip netns add "$ns"
      # Created directly inside the namespaces: no device ever appears in this machine's network.
      ip link add eth0 netns "$ns" type veth peer name "p$i" netns "$hub"
      ip -n "$hub" link set "p$i" master br0 up
      ip -n "$ns" addr add "$subnet.$i/24" dev eth0
      ip -n "$ns" link set eth0 up
      ip -n "$ns" link set lo up
      echo "$host $subnet.$i"
    done
    done_ok=true
    ;;
  down)
    for ns in $(namespaces); do ip netns delete "$ns"; done
    ;;
  addr)
    [ $# -eq 1 ] || die "usage: netns.sh addr PREFIX HOST"
    ns="$prefix-$1"
    ip netns pids "$ns" >/dev/null 2>&1 || die "no namespace $ns"
    ip -n "$ns" -4 -o addr show dev eth0 | awk '{print $4}' | cut -d/ -f1
    ;;
  *) die "unknown action '$action' (up, down, addr)" ;;
esac
