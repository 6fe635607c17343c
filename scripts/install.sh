# Sourced by the suite's scripts: installs what they need on a fresh machine, when missing.

# apt_install WHO PACKAGE...: the packages with apt-get when running as root where apt-get is;
# otherwise returns 1 and the caller says what is needed.
apt_install() {
  local who="$1"
  shift
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "$who: installing $* with apt-get" >&2
    apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >&2
  else
    return 1
  fi
}

# node_install WHO: Node.js and npm, from Debian's packages when the machine lacks them (CI
# runs as root); returns 2 saying what is needed when they cannot be had.
node_install() {
  local who="$1" tool
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    apt_install "$who" nodejs npm || true
  fi
  for tool in node npm; do
    if ! command -v "$tool" >/dev/null 2>&1; then
      echo "$who: '$tool' not found on PATH (Node.js >= 18 is required)" >&2
      return 2
    fi
  done
}

# npm_install WHO PREFIX PACKAGE VERSION: exactly that version of the npm package into PREFIX
# (its node_modules), unless it is there already; npm's log only on failure.
npm_install() {
  local who="$1" prefix="$2" package="$3" version="$4" installed log
  installed="$(node -e 'try{process.stdout.write(String(require(process.argv[1]).version))}catch(e){}' \
    "$prefix/node_modules/$package/package.json" 2>/dev/null || true)"
  if [ "$installed" = "$version" ]; then
    return 0
  fi
  echo "$who: installing $package@$version into $prefix" >&2
  mkdir -p "$prefix"
  log="$(mktemp)"
  if ! npm install --prefix "$prefix" --save-exact --no-audit --no-fund --loglevel=error \
      "$package@$version" >"$log" 2>&1; then
    cat "$log" >&2
    rm -f "$log"
    echo "$who: npm install of $package@$version failed" >&2
    return 2
  fi
  rm -f "$log"
}

# browser_install WHO: Debian's Chromium (with apt-get, when missing) and npm puppeteer-core into
# $ROOT/.tools/browser (puppeteer-core downloads no browser: it drives the system's Chromium);
# exports CHROMIUM and BROWSER_PREFIX for the node scripts. The caller sets ROOT.
PUPPETEER_CORE_VERSION="26.3.0"
browser_install() {
  local who="$1"
  CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
  if [ ! -x "$CHROMIUM" ] && ! apt_install "$who" chromium; then
    echo "$who: $CHROMIUM not found (apt-get install chromium)" >&2
    return 2
  fi
  BROWSER_PREFIX="$ROOT/.tools/browser"
  npm_install "$who" "$BROWSER_PREFIX" puppeteer-core "$PUPPETEER_CORE_VERSION" || return 2
  export CHROMIUM BROWSER_PREFIX
}
