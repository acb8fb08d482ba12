from trotcli.cli import main

main()
