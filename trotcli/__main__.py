from trotcli.cli import main

# guarded: a worker process that imports this module (spawn, forkserver) must not run the CLI
if __name__ == "__main__":
    main()
