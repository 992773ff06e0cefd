# fflight: the command-line client.
