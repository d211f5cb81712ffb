#!/usr/bin/env bash
# Prints the Java classpath of Debian's OWL API (libowlapi-java) and its
# dependencies, leaving out the logging bridges that clash with each other.
set -euo pipefail
pkgs=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
  --no-breaks --no-replaces --no-enhances libowlapi-java | grep -E '^[a-z]' | grep java | sort -u)
for p in $pkgs libowlapi-java; do
  dpkg -L "$p" 2>/dev/null | grep '^/usr/share/java/.*\.jar$' | grep -v -E -- '-[0-9][0-9.]*[a-z0-9.-]*\.jar$' || true
done | sort -u \
  | grep -v -E 'log4j-over-slf4j|slf4j-jdk|slf4j-simple|slf4j-nop|logback|slf4j-jcl|slf4j-log4j|slf4j-reload|slf4j-migrator|slf4j-ext' \
  | paste -sd: -
