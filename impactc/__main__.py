from impactc.cli import main

main()
