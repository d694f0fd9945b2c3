color f()
{
    return texture("no/such/texture.png", S, T);
}
