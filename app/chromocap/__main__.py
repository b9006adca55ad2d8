from chromocap.cli import main

raise SystemExit(main())
