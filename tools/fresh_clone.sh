#!/usr/bin/env bash
# The fresh-clone check: clone the current commit into a new directory (under /tmp unless
# a parent directory is given, e.g. /srv or /home/someone) and run the README's two
# commands there, in order, with no standard input, as a new user would. Each command's
# exit status and wall time are printed; the exit status is 0 only if both pass.
#
#   bash tools/fresh_clone.sh            # clone under /tmp
#   bash tools/fresh_clone.sh /srv       # clone under /srv
#   KEEP=1 bash tools/fresh_clone.sh     # keep the clone (it is removed on success)
#   bash tools/fresh_clone.sh --list     # only print the commands it would run
#
# The commands are read from the README's first ```sh block, so the check runs what the
# README promises. Uncommitted changes are not in the clone: commit first.
#
# The project's shared whole drives (not shipped; tests skip without them) are found beside
# a checkout (shared/vehicles/logs in it or a parent folder). A clone under /tmp is beside
# none, so the folder this checkout finds is passed to it in AEBD_VEHICLE_LOGS: the clone
# then runs the same tests as this checkout and CI.
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

# The README's first sh block: one command per line, comments dropped.
readme_commands() {
    awk '/^```sh/{on=1; next} on && /^```/{exit} on' "$1" \
        | sed 's/[[:space:]]*#.*$//' | sed '/^[[:space:]]*$/d'
}
if [ "${1:-}" = --list ]; then
    readme_commands "$here/README.md"
    exit 0
fi
parent=${1:-/tmp}
if [ ! -d "$parent" ]; then
    echo "fresh_clone: no such directory: $parent" >&2
    exit 2
fi
commit=$(git -C "$here" rev-parse HEAD) || { echo "fresh_clone: $here is not a git checkout" >&2; exit 2; }
if [ -n "$(git -C "$here" status --porcelain --untracked-files=no)" ]; then
    echo "fresh_clone: warning: uncommitted changes are not in the clone" >&2
fi
if [ -z "${AEBD_VEHICLE_LOGS:-}" ]; then
    d=$here
    while [ "$d" != / ]; do
        if [ -d "$d/shared/vehicles/logs" ]; then
            export AEBD_VEHICLE_LOGS="$d/shared/vehicles/logs"
            break
        fi
        d=$(dirname "$d")
    done
fi
echo "== shared vehicle logs: ${AEBD_VEHICLE_LOGS:-none (the tests that need them skip)}"
dir=$(mktemp -d "$parent/aebd-fresh.XXXXXX")
echo "== fresh clone of ${commit:0:12} into $dir"
git clone -q --no-hardlinks "$here" "$dir/aebd" && git -C "$dir/aebd" checkout -q "$commit" || exit 2
mapfile -t commands < <(readme_commands "$dir/aebd/README.md")
if [ ${#commands[@]} -eq 0 ]; then
    echo "fresh_clone: no commands in the README's first sh block" >&2
    exit 2
fi
status=0
summary=()
for cmd in "${commands[@]}"; do
    echo "== $cmd"
    t0=$(date +%s)
    (cd "$dir/aebd" && bash -c "$cmd" </dev/null)
    rc=$?
    took=$(($(date +%s) - t0))
    summary+=("$(printf '%-24s exit %3d  %dm %02ds' "$cmd" "$rc" $((took / 60)) $((took % 60)))")
    [ $rc -eq 0 ] || status=1
done
echo "== fresh clone of ${commit:0:12} in $dir"
printf '%s\n' "${summary[@]}"
if [ $status -eq 0 ] && [ -z "${KEEP:-}" ]; then
    rm -rf "$dir"
else
    echo "kept $dir"
fi
exit $status
