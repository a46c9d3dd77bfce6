#!/usr/bin/env bash
# Installs deburr on a robot cell host: the binary, the systemd units, the configs under
# etc/deburr, the tmpfiles.d entry for /run/deburr, the docs, and the system user deburr.
#
#   deploy/install.sh [--prefix DIR] [--binary PATH] [--dry-run]
#
#   --prefix DIR   install under DIR instead of / (an image being built, a test). The units and
#                  configs still name /usr/local/bin/deburr and /etc/deburr: the paths the host
#                  will see. Under a prefix other than / no user is created, systemd is not
#                  told, and /run/deburr is not created.
#   --binary PATH  the deburr executable to install [default: target/release/deburr of this
#                  checkout; build it with `cargo build --release`]
#   --dry-run      print every action, change nothing
#
# Config files that already exist and differ are kept: the new one is written beside as
# FILE.new. Nothing is enabled or started: a robot must not start a job because a host booted.
set -euo pipefail

usage() {
    sed -n '2,/^set -euo/p' "$0" | sed -e '/^set -euo/d' -e 's/^# \{0,1\}//'
}

die() {
    echo "install.sh: $*" >&2
    exit 2
}

prefix=/
binary=
dry_run=0
while [[ $# -gt 0 ]]; do
    case "$1" in
    --prefix)
        [[ $# -ge 2 ]] || die "--prefix needs a folder"
        prefix=$2
        shift 2
        ;;
    --prefix=*)
        prefix=${1#--prefix=}
        shift
        ;;
    --binary)
        [[ $# -ge 2 ]] || die "--binary needs a path"
        binary=$2
        shift 2
        ;;
    --binary=*)
        binary=${1#--binary=}
        shift
        ;;
    --dry-run)
        dry_run=1
        shift
        ;;
    -h | --help)
        usage
        exit 0
        ;;
    *)
        die "unknown argument '$1'; accepted: --prefix DIR, --binary PATH, --dry-run, --help"
        ;;
    esac
done

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
checkout=$(dirname "$here")
[[ -n $binary ]] || binary=$checkout/target/release/deburr
[[ -f $binary && -x $binary ]] ||
    die "no executable at $binary: build it with 'cargo build --release', or pass --binary PATH"
[[ -n $prefix ]] || die "--prefix is empty; accepted: a folder, / for the host itself"
case "$prefix" in
/*) ;;
*) prefix=$PWD/$prefix ;;
esac
# "" for /, else the prefix without a trailing slash; every target below is $root/...
root=${prefix%/}
while [[ $root == */ ]]; do root=${root%/}; done
on_host=0
[[ -z $root ]] && on_host=1

# Prints an action, then runs it unless --dry-run.
run() {
    printf '+'
    printf ' %q' "$@"
    printf '\n'
    if [[ $dry_run -eq 0 ]]; then
        "$@"
    fi
}

note() {
    echo "install.sh: $*"
}

# install_config SRC DEST: a config file the integrator may have edited is never overwritten.
install_config() {
    local src=$1 dest=$2
    if [[ -e $dest ]] && ! cmp -s "$src" "$dest"; then
        note "keeping the edited $dest; the shipped version goes to $dest.new"
        run install -m 0644 "$src" "$dest.new"
    else
        run install -m 0644 "$src" "$dest"
    fi
}

[[ $dry_run -eq 1 ]] && note "dry run: printing the actions, changing nothing"
note "installing $binary under ${root:-/}"

run install -d -m 0755 "$root/usr/local/bin"
run install -m 0755 "$binary" "$root/usr/local/bin/deburr"

run install -d -m 0755 "$root/etc/deburr" "$root/etc/deburr/robots"
install_config "$here/job.toml" "$root/etc/deburr/job.toml"
install_config "$here/iceoryx2.toml" "$root/etc/deburr/iceoryx2.toml"
install_config "$here/deburr.env" "$root/etc/deburr/deburr.env"
install_config "$here/robots/m16ib.toml" "$root/etc/deburr/robots/m16ib.toml"
install_config "$here/robots/m16ib20.toml" "$root/etc/deburr/robots/m16ib20.toml"

run install -d -m 0755 "$root/etc/systemd/system" "$root/etc/tmpfiles.d"
for unit in deburr-controller.service deburr-planner.service deburr-cpu-dma-latency.service; do
    run install -m 0644 "$here/systemd/$unit" "$root/etc/systemd/system/$unit"
done
run install -m 0644 "$here/tmpfiles.d/deburr.conf" "$root/etc/tmpfiles.d/deburr.conf"

run install -d -m 0755 "$root/usr/local/share/doc/deburr"
run install -m 0644 "$here/README.md" "$root/usr/local/share/doc/deburr/README.md"

if [[ $on_host -eq 0 ]]; then
    note "prefix $root is not /: skipping the user deburr, /run/deburr and systemctl daemon-reload"
elif [[ $EUID -ne 0 ]]; then
    note "not root: skipping the user deburr, /run/deburr and systemctl daemon-reload (run again with sudo)"
else
    if getent passwd deburr >/dev/null; then
        note "user deburr exists"
    else
        # A system user: no login, no home of its own, and exempt from logind's RemoveIPC.
        run useradd --system --user-group --home-dir /var/lib/deburr --no-create-home \
            --shell /usr/sbin/nologin --comment "deburr planner and controller" deburr
    fi
    if command -v systemd-tmpfiles >/dev/null; then
        run systemd-tmpfiles --create /etc/tmpfiles.d/deburr.conf
    else
        note "systemd-tmpfiles not found: create /run/deburr (owner deburr, mode 0750) by hand"
    fi
    if [[ -d /run/systemd/system ]]; then
        run systemctl daemon-reload
    else
        note "systemd is not running on this host: skipping systemctl daemon-reload"
    fi
fi

note "done. Before a robot moves, run the soak test (README.md), then: systemctl start deburr-planner"
