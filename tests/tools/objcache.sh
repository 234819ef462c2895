#!/usr/bin/env bash
# A content-addressed object cache for the test session: the same translation unit compiled with
# the same flags by the same compiler is compiled once, whichever build folder, model copy or
# worker asks (the suite builds the same generated C in a dozen variants). Used as CMake's
# CMAKE_C_COMPILER_LAUNCHER, or as a prefix to a compiler command:
#     TRICEPT_OBJECT_CACHE=DIR objcache.sh cc -O2 -c file.c -o file.o
# The key is the SHA-256 of the compiler (path, size, mtime), the flags that reach code
# generation (not -I, -D, -o or the dependency-file options: those act through the preprocessed
# text) and the preprocessed text, its line markers reduced to file names, so that the same code
# in another folder hits. The preprocessing run writes the dependency file the build asked for;
# a hit replays the compiler's diagnostics. Anything that is not a single-source object compile,
# or any preprocessing failure, runs the compiler unchanged. Without TRICEPT_OBJECT_CACHE it is
# the compiler (as with TRICEPT_OBJECT_CACHE=0). Objects built with -g keep the first compile's
# source paths in their debug information (as ccache's hash_dir = false does). Each lookup appends "hit" or "miss" to DIR/log.
set -u
compiler=$1
shift
cache=${TRICEPT_OBJECT_CACHE:-}
if [ -z "$cache" ] || [ "$cache" = 0 ]; then exec "$compiler" "$@"; fi

args=("$@")
n=${#args[@]}
out= depfile= deps=0 compile=0 sources=0 optimised=0
flags=()
i=0
while [ "$i" -lt "$n" ]; do
  a=${args[i]}
  case $a in
    -c) compile=1 ;;
    -o) out=${args[i + 1]:-}; i=$((i + 1)) ;;
    -MF) depfile=${args[i + 1]:-}; i=$((i + 1)) ;;
    -MT | -MQ) i=$((i + 1)) ;;
    -MD | -MMD) deps=1 ;;
    -MP) ;;
    -I | -D | -U | -include | -isystem | -iquote | -idirafter | -imacros) i=$((i + 1)) ;;
    -I* | -D* | -U*) ;;
    -E | -S | -M | -MM | -x | - | -save-temps*) exec "$compiler" "$@" ;;
    -O0) flags+=("$a"); optimised=0 ;;
    -O*) flags+=("$a"); optimised=1 ;;
    -*) flags+=("$a") ;;
    *) sources=$((sources + 1)) ;;
  esac
  i=$((i + 1))
done
# An unoptimised compile costs about what looking it up does (the preprocessing and the hash), and
# the suite's unoptimised builds are of models drawn once: those go straight to the compiler.
if [ "$compile" != 1 ] || [ -z "$out" ] || [ "$sources" != 1 ] || { [ "$deps" = 1 ] && [ -z "$depfile" ]; } ||
  [ "$optimised" != 1 ]; then
  exec "$compiler" "$@"
fi

mkdir -p "$cache" 2>/dev/null
tmp="$out.objcache.$$"
pre=()
i=0
while [ "$i" -lt "$n" ]; do
  a=${args[i]}
  case $a in
    -c) pre+=(-E) ;;
    -o) pre+=(-o "$tmp.i"); i=$((i + 1)) ;;
    *) pre+=("$a") ;;
  esac
  i=$((i + 1))
done
if ! "$compiler" "${pre[@]}" 2>/dev/null; then
  rm -f "$tmp.i"
  exec "$compiler" "$@"
fi
path=$(command -v "$compiler") || path=$compiler
key=$({
  printf '%s\n' "$compiler" "$path" "$(stat -L -c '%s %Y' "$path" 2>/dev/null)" "${flags[@]}" "--"
  sed -E 's@^(# [0-9]+ ")[^"]*/@\1@' "$tmp.i"
} | sha256sum)
rm -f "$tmp.i"
key=${key%% *}
entry="$cache/${key:0:2}/$key"
if [ -f "$entry.o" ] && cp "$entry.o" "$out" 2>/dev/null; then
  [ -s "$entry.err" ] && cat "$entry.err" >&2
  echo hit >>"$cache/log"
  exit 0
fi
"$compiler" "$@" 2>"$tmp.err"
status=$?
cat "$tmp.err" >&2
if [ "$status" = 0 ] && mkdir -p "$cache/${key:0:2}"; then
  # The diagnostics first: a reader that finds the object finds them too. Renames are atomic, so
  # two workers storing the same key leave one whole copy.
  mv -f "$tmp.err" "$entry.err.$$" && mv -f "$entry.err.$$" "$entry.err" &&
    cp "$out" "$entry.o.$$" && mv -f "$entry.o.$$" "$entry.o"
fi
rm -f "$tmp.err" "$entry.o.$$" "$entry.err.$$"
echo miss >>"$cache/log"
exit "$status"
