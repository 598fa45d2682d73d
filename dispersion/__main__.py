from dispersion.cli.main import main

raise SystemExit(main())
