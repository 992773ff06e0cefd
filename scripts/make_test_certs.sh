#!/bin/sh
# Test certificates for fflightd's TLS (docs/SECURITY.md), with the openssl
# command-line tool, into DIR (made if missing):
#   ca.pem ca.key                  a test CA
#   server.pem server.key          signed by it, for localhost and 127.0.0.1
#   client.pem client.key          a client certificate (CN and DNS name fflight-client)
#   other-ca.pem                   a second CA, and other-client.pem/.key signed by it
#   other-server.pem/.key          signed by the second CA, for localhost (a reload to a new CA)
#   expired-client.pem/.key        signed by the test CA, expired
#   unlisted-client.pem/.key       signed by the test CA, named "stranger"
# Keys are EC P-256, mode 0600. For tests and trials only: a deployment
# gets its certificates from its own CA.
#
#   scripts/make_test_certs.sh /tmp/certs
#   fflightd --listen 0.0.0.0:7878 --tls-cert /tmp/certs/server.pem --tls-key /tmp/certs/server.key
#   fflight health --server 127.0.0.1:7878 --tls-ca /tmp/certs/ca.pem
set -eu
if [ $# -ne 1 ]; then
    echo "usage: $0 DIR" >&2
    exit 2
fi
dir=$1
mkdir -p "$dir"
cd "$dir"
umask 077

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

ca() { # NAME CN
    key "$1.key"
    openssl req -x509 -new -key "$1.key" -out "$1.pem" -days 3650 -subj "/CN=$2" \
        -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign 2>/dev/null
}

leaf() { # NAME CA CN DAYS SAN USAGE
    key "$1.key"
    openssl req -new -key "$1.key" -out "$1.csr" -subj "/CN=$3" 2>/dev/null
    printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=%s\nsubjectAltName=%s\n' \
        "$6" "$5" >"$1.ext"
    openssl x509 -req -in "$1.csr" -CA "$2.pem" -CAkey "$2.key" -CAcreateserial -days "$4" -extfile "$1.ext" \
        -out "$1.pem" 2>/dev/null
    rm -f "$1.csr" "$1.ext"
}

ca ca "fflight test CA"
ca other-ca "fflight other test CA"
leaf server ca localhost 825 "DNS:localhost,IP:127.0.0.1,IP:::1" serverAuth
leaf client ca fflight-client 825 "DNS:fflight-client" clientAuth
leaf other-server other-ca localhost 825 "DNS:localhost,IP:127.0.0.1,IP:::1" serverAuth
leaf other-client other-ca fflight-client 825 "DNS:fflight-client" clientAuth
leaf expired-client ca fflight-client -1 "DNS:fflight-client" clientAuth
leaf unlisted-client ca stranger 825 "DNS:stranger" clientAuth
rm -f ./*.srl
chmod 600 ./*.key
chmod 644 ./*.pem
echo "test certificates in $dir"
