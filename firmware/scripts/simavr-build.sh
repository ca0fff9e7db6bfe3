#!/bin/sh
# Builds the simavr harness (firmware/simavr/cdpr-simavr.c) against Debian's libsimavr
# (apt-get install simavr libsimavr-dev libelf-dev) into firmware/simavr/build/cdpr-simavr.
set -eu
here=$(cd "$(dirname "$0")/../simavr" && pwd)
mkdir -p "$here/build"
# -lutil: openpty
${CC:-cc} -O2 -Wall -Wextra -o "$here/build/cdpr-simavr" "$here/cdpr-simavr.c" -lsimavr -lelf -lutil
echo "$here/build/cdpr-simavr"
