# Sourced by scripts/bootstrap.sh and scripts/make_detector_model.sh: Debian packages installed
# when missing (as root), else a sentence saying what to install.
#   need_system_package WHO "CHECK COMMAND" "PACKAGES" "WHY" [optional]
# CHECK COMMAND succeeds when the package is there; "optional": a non-root run goes on without it.
need_system_package() {
    who=$1 check=$2 packages=$3 why=$4 optional=${5:-}
    if sh -c "$check" >/dev/null 2>&1; then
        return 0
    fi
    if [ "$(id -u)" = "0" ]; then
        echo "$who: installing $packages ($why)"
        apt-get update -qq
        # shellcheck disable=SC2086  # the package list splits on purpose
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $packages >/dev/null
        return 0
    fi
    echo "$who: $packages missing ($why); as root: apt-get install $packages" >&2
    [ "$optional" = "optional" ] || exit 1
}
