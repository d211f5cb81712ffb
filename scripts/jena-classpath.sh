#!/usr/bin/env bash
# Prints the Java classpath of Debian's Apache Jena (libapache-jena-java)
# for running `riotcmd.riot`. Debian 12's package relocates Jena's embedded
# Xerces classes to `xerces.*` but leaves their message resources under
# `org/apache/jena/ext/xerces/`, so Jena fails to initialise ("internal
# error" in XSSimpleTypeDecl); a small jar with the resources at the
# relocated path, built once into DIR (default: a cache directory), is put
# first on the classpath.
set -euo pipefail
dir="${1:-${XDG_CACHE_HOME:-$HOME/.cache}/wasn/jena}"
mkdir -p "$dir"
fix="$dir/jena-xerces-resources.jar"
if [ ! -f "$fix" ] && [ -f /usr/share/java/jena-core.jar ]; then
  work="$(mktemp -d)"
  (cd "$work" && unzip -q /usr/share/java/jena-core.jar 'org/apache/jena/ext/xerces/*' \
    && mkdir -p fixed && cp -r org/apache/jena/ext/xerces fixed/xerces \
    && find fixed -name '*.class' -delete \
    && (cd fixed && jar cf "$fix" .))
  rm -rf "$work"
fi
pkgs=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
  --no-breaks --no-replaces --no-enhances libapache-jena-java | grep -E '^[a-z]' | grep java | sort -u)
jars=$(for p in $pkgs libapache-jena-java; do
  dpkg -L "$p" 2>/dev/null | grep '^/usr/share/java/.*\.jar$' | grep -v -E -- '-[0-9][0-9.]*[a-z0-9.-]*\.jar$' || true
done | sort -u \
  | grep -v -E 'log4j-over-slf4j|slf4j-jdk|slf4j-simple|slf4j-nop|logback|slf4j-jcl|slf4j-log4j|slf4j-reload|slf4j-migrator|slf4j-ext' \
  | paste -sd: -)
echo "$fix:$jars"
